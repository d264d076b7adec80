rule tables:
    input:
        RUN_FILES,
    output:
        runs=f"{ROOT}/tables/runs.csv",
        intervals=f"{ROOT}/tables/intervals.csv",
    log:
        f"{LOGS}/analyse/tables.log",
    params:
        code=ANALYSIS_CODE,
        # What each run must have been made with, checked against the file; as sorted JSON, so
        # that the order of keys in a config file does not count as a change.
        scenes=json.dumps(RUN_SCENES, sort_keys=True),
    script:
        "../scripts/tables.py"


rule beverloo:
    input:
        runs=f"{ROOT}/tables/runs.csv",
    output:
        f"{ROOT}/tables/beverloo.csv",
    log:
        f"{LOGS}/analyse/beverloo.log",
    params:
        code=ANALYSIS_CODE,
    script:
        "../scripts/beverloo.py"


rule survival:
    input:
        intervals=f"{ROOT}/tables/intervals.csv",
        beverloo=f"{ROOT}/tables/beverloo.csv",
        runs=f"{ROOT}/tables/runs.csv",
    output:
        curve=f"{ROOT}/tables/survival.csv",
        tau=f"{ROOT}/tables/tau.csv",
        law=f"{ROOT}/tables/tau_law.csv",
    log:
        f"{LOGS}/analyse/survival.log",
    params:
        code=ANALYSIS_CODE,
        studies=config.get("survival", []),
    script:
        "../scripts/survival.py"


rule flow_laws:
    input:
        intervals=f"{ROOT}/tables/intervals.csv",
        beverloo=f"{ROOT}/tables/beverloo.csv",
        runs=f"{ROOT}/tables/runs.csv",
    output:
        f"{ROOT}/tables/flow_laws.csv",
    log:
        f"{LOGS}/analyse/flow_laws.log",
    params:
        code=ANALYSIS_CODE,
    script:
        "../scripts/flow_laws.py"


rule avalanches:
    input:
        intervals=f"{ROOT}/tables/intervals.csv",
    output:
        curve=f"{ROOT}/tables/avalanche_sizes.csv",
        tail=f"{ROOT}/tables/avalanche_tail.csv",
    log:
        f"{LOGS}/analyse/avalanches.log",
    params:
        code=ANALYSIS_CODE,
    script:
        "../scripts/avalanches.py"
