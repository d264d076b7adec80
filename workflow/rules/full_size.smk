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
        scenes=json.dumps(FULL_SIZE_SCENES, sort_keys=True),
    script:
        "../scripts/tables.py"


def full_size_inputs(wildcards=None):
    if not FULL_SIZE_FILES:
        raise ValueError("this preset has no full_size: key, so the full_size target has nothing "
                         "to run; add one (config/README.md, 'full_size')")
    return FULL_SIZE_TABLE


# snakemake -j2 full_size: the full-size runs and their table alone.
rule full_size:
    input:
        full_size_inputs,
