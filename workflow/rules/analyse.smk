rule tables:
    input:
        RUN_FILES,
    output:
        runs="results/tables/runs.csv",
        intervals="results/tables/intervals.csv",
    log:
        "logs/analyse/tables.log",
    params:
        code=ANALYSIS_CODE,
    script:
        "../scripts/tables.py"


rule beverloo:
    input:
        runs="results/tables/runs.csv",
    output:
        "results/tables/beverloo.csv",
    log:
        "logs/analyse/beverloo.log",
    params:
        code=ANALYSIS_CODE,
    script:
        "../scripts/beverloo.py"


rule survival:
    input:
        intervals="results/tables/intervals.csv",
        beverloo="results/tables/beverloo.csv",
        runs="results/tables/runs.csv",
    output:
        curve="results/tables/survival.csv",
        tau="results/tables/tau.csv",
        law="results/tables/tau_law.csv",
    log:
        "logs/analyse/survival.log",
    params:
        code=ANALYSIS_CODE,
        studies=config.get("survival", []),
    script:
        "../scripts/survival.py"
