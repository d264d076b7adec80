rule tables:
    input:
        RUN_FILES,
    output:
        runs=report(f"{ROOT}/tables/runs.csv", caption="../report/tables/runs.rst", category="Tables"),
        intervals=f"{ROOT}/tables/intervals.csv",
    log:
        f"{LOGS}/analyse/tables.log",
    params:
        code=ANALYSIS_CODE,
        scenes=expected_scenes(RUN_SCENES),
    script:
        "../scripts/tables.py"


rule beverloo:
    input:
        runs=f"{ROOT}/tables/runs.csv",
    output:
        report(f"{ROOT}/tables/beverloo.csv", caption="../report/tables/beverloo.rst", category="Tables"),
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
        tau=report(f"{ROOT}/tables/tau.csv", caption="../report/tables/tau.rst", category="Tables"),
        law=report(f"{ROOT}/tables/tau_law.csv", caption="../report/tables/tau_law.rst", category="Tables"),
    log:
        f"{LOGS}/analyse/survival.log",
    params:
        code=ANALYSIS_CODE,
        studies=json.dumps(config.get("survival", []), sort_keys=True),  # key order is no change
    script:
        "../scripts/survival.py"


rule flow_laws:
    input:
        intervals=f"{ROOT}/tables/intervals.csv",
        beverloo=f"{ROOT}/tables/beverloo.csv",
        runs=f"{ROOT}/tables/runs.csv",
    output:
        report(f"{ROOT}/tables/flow_laws.csv", caption="../report/tables/flow_laws.rst", category="Tables"),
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
        tail=report(f"{ROOT}/tables/avalanche_tail.csv", caption="../report/tables/avalanche_tail.rst", category="Tables"),
    log:
        f"{LOGS}/analyse/avalanches.log",
    params:
        code=ANALYSIS_CODE,
    script:
        "../scripts/avalanches.py"


rule arch_tables:  # the arch census of every grid run (hopper_sim.analysis.arches)
    input:
        runs=RUN_FILES,
    output:
        arches=report(f"{ROOT}/tables/arches.csv", caption="../report/tables/arches.rst", category="Arches"),
        releases=f"{ROOT}/tables/arch_releases.csv",
    log:
        f"{LOGS}/analyse/arch_tables.log",
    params:
        code=ANALYSIS_CODE,
    script:
        "../scripts/arches.py"
