# snakemake -j2 release_study: how much the empty time and the jam count depend on how jams are
# released (tap or kick, and their strength). Its runs are ordinary campaign runs (rule simulate).


rule release_study:
    input:
        study_target("release_study", "release_study", RELEASE_FILES, RELEASE_OUTPUTS),


rule release_study_tables:
    input:
        RELEASE_FILES,
    output:
        runs=RELEASE_RUNS,
        intervals=f"{ROOT}/tables/release_study_intervals.csv",
    log:
        f"{LOGS}/analyse/release_study_tables.log",
    params:
        code=ANALYSIS_CODE,
        scenes=expected_scenes(RELEASE_SCENES),
    script:
        "../scripts/tables.py"


rule release_study_summary:
    input:
        runs=RELEASE_RUNS,
    output:
        report(f"{ROOT}/tables/release_study.csv", caption="../report/tables/release_study.rst", category="Jamming"),
    log:
        f"{LOGS}/analyse/release_study.log",
    params:
        code=ANALYSIS_CODE,
        order=lambda wc: campaign.release_order(config),
    script:
        "../scripts/release_study.py"

