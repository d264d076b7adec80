rule report:
    input:
        runs="results/tables/runs.csv",
        intervals="results/tables/intervals.csv",
        beverloo="results/tables/beverloo.csv",
        tau="results/tables/tau.csv",
        law="results/tables/tau_law.csv",
        figures=expand("results/figures/{fig}.png", fig=FIGURES),
        thesis_config=THESIS_CONFIG,
    output:
        "results/report.md",
    log:
        "logs/report.log",
    params:
        config=config,
        code=ANALYSIS_CODE,
    script:
        "../scripts/report.py"
