# snakemake -j2 model_study: which sub-model moves the angle dependence (rolling resistance,
# restitution, size spread, wall friction, ...: the preset's model_study: variants). Its runs are
# ordinary campaign runs (rule simulate, same layout and scene-hash identity); not part of the
# default target.

MODEL_SCENES = campaign.model_study_run_files(config)
MODEL_FILES = list(MODEL_SCENES)
ALL_RUN_SCENES.update(MODEL_SCENES)  # rule simulate finds a run's scene there
MODEL_RUNS = f"{ROOT}/tables/model_study_runs.csv"
MODEL_TABLE = f"{ROOT}/tables/model_study.csv"
MODEL_OUTPUTS = [MODEL_TABLE] + expand(f"{ROOT}/figures/model_study.{{ext}}", ext=["png", "pdf"])


def model_study_report_inputs(wildcards=None):
    """The report's sub-model section reads the study's table where snakemake model_study has
    made it (the default target never makes it)."""
    return [MODEL_TABLE] if MODEL_FILES and Path(MODEL_TABLE).exists() else []


rule model_study:
    input:
        study_target("model_study", "model_study", MODEL_FILES, MODEL_OUTPUTS),


rule model_study_tables:
    input:
        MODEL_FILES,
    output:
        runs=MODEL_RUNS,
        intervals=f"{ROOT}/tables/model_study_intervals.csv",
    log:
        f"{LOGS}/analyse/model_study_tables.log",
    params:
        code=ANALYSIS_CODE,
        scenes=expected_scenes(MODEL_SCENES),
    script:
        "../scripts/tables.py"


rule model_study_summary:
    input:
        runs=MODEL_RUNS,
    output:
        report(MODEL_TABLE, caption="../report/tables/model_study.rst", category="Sub-model study"),
    log:
        f"{LOGS}/analyse/model_study.log",
    params:
        code=ANALYSIS_CODE,
        listing=json.dumps(campaign.model_study_listing(config) if MODEL_FILES else [], sort_keys=True),
        observable=(config.get("model_study") or {}).get("observable", "steady_rate"),
    script:
        "../scripts/model_study.py"
