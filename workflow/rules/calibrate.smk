# snakemake -j2 calibrate: fit the free contact parameters of calibration: to the experiment's
# Beverloo lines (docs/analyses.md#calibration). Its runs are ordinary campaign runs (rule simulate, same
# layout and scene-hash identity); it is not part of the default target.

# {path: resolved scene} of the designed runs (and the reference runs of the thesis' model).
CALIB_SCENES = campaign.calibration_run_files(config)
CALIB_FILES = list(CALIB_SCENES)
ALL_RUN_SCENES.update(CALIB_SCENES)  # rule simulate finds a run's scene there
CALIB_TABLES = {t: f"{ROOT}/tables/{t}.csv" for t in ("calibration", "calibration_points", "calibration_fidelity")}
CALIB_OUTPUTS = (list(CALIB_TABLES.values()) + [f"{ROOT}/calibrated.yaml"]
                 + expand(f"{ROOT}/figures/calibration.{{ext}}", ext=["png", "pdf"]))


def calibration_report_inputs(wildcards=None):
    """The report's fidelity section reads the calibration's tables, and shows its figure, where
    snakemake calibrate has made them (the default target never makes them); as the report's
    inputs they are in the HTML report too."""
    paths = list(CALIB_TABLES.values()) + [f"{ROOT}/figures/calibration.png"]
    return [p for p in paths if CALIB_FILES and Path(p).exists()]


rule calibrate:
    input:
        study_target("calibration", "calibrate", CALIB_FILES, CALIB_OUTPUTS),


rule calibration_tables:
    input:
        CALIB_FILES,
    output:
        runs=f"{ROOT}/tables/calibration_runs.csv",
        intervals=f"{ROOT}/tables/calibration_intervals.csv",
    log:
        f"{LOGS}/analyse/calibration_tables.log",
    params:
        code=ANALYSIS_CODE,
        scenes=json.dumps(CALIB_SCENES, sort_keys=True),
    script:
        "../scripts/tables.py"


rule calibration_fit:
    input:
        runs=f"{ROOT}/tables/calibration_runs.csv",
    output:
        parameters=report(CALIB_TABLES["calibration"], caption="../report/tables/calibration.rst",
                          category="Calibration"),
        points=CALIB_TABLES["calibration_points"],
        fidelity=report(CALIB_TABLES["calibration_fidelity"],
                        caption="../report/tables/calibration_fidelity.rst", category="Calibration"),
        preset=f"{ROOT}/calibrated.yaml",
    log:
        f"{LOGS}/analyse/calibration_fit.log",
    params:
        code=ANALYSIS_CODE,
        config=config,
    script:
        "../scripts/calibrate.py"
