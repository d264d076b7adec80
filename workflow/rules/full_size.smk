# The thesis' quoted cases at the thesis' own size (full_size:): ordinary campaign runs; their
# table feeds the report's full-size section and its measured throughput the cost estimate.
rule full_size_tables:
    input:
        FULL_SIZE_FILES,
    output:
        runs=f"{ROOT}/tables/full_size_runs.csv",
        intervals=f"{ROOT}/tables/full_size_intervals.csv",
    log:
        f"{LOGS}/analyse/full_size_tables.log",
    params:
        code=ANALYSIS_CODE,
        scenes=expected_scenes(FULL_SIZE_SCENES),
    script:
        "../scripts/tables.py"


# snakemake -j2 full_size: the full-size runs and their table alone.
rule full_size:
    input:
        study_target("full_size", "full_size", FULL_SIZE_FILES, FULL_SIZE_TABLE),
