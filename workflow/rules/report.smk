rule report:
    input:
        runs=f"{ROOT}/tables/runs.csv",
        intervals=f"{ROOT}/tables/intervals.csv",
        beverloo=f"{ROOT}/tables/beverloo.csv",
        tau=f"{ROOT}/tables/tau.csv",
        law=f"{ROOT}/tables/tau_law.csv",
        figures=expand(f"{ROOT}/figures/{{fig}}.png", fig=FIGURES),
        thesis_config=THESIS_CONFIG,
    output:
        f"{ROOT}/report.md",
    log:
        f"{LOGS}/report.log",
    params:
        config=config,
        code=ANALYSIS_CODE,
    script:
        "../scripts/report.py"
