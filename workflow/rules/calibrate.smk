# snakemake -j2 calibrate: fit the free contact parameters of calibration: to the experiment's
# Beverloo lines (docs/calibration.md). Its runs are ordinary campaign
# runs (rule simulate, same layout and scene-hash identity); it is not part of the default target.
# Two designs: a space-filling one (lhs, sobol: every run known from the config, Gaussian-process
# surrogates), and a sequential one (one parameter on a log scale, in rounds: the checkpoint
# calibration_round fits every run so far and writes the next round's proposal, whose runs an
# input function reads back; finished runs, rounds and runs' checkpoints are reused when the
# same command runs again, so it can be run in pieces).

import os

# {path: resolved scene} of the designed runs (and the reference runs of the thesis' model); for a
# sequential design, round 0's.
CALIB_SCENES = campaign.calibration_run_files(config)
CALIB_FILES = list(CALIB_SCENES)
ALL_RUN_SCENES.update(CALIB_SCENES)  # rule simulate finds a run's scene there
CALIB_TABLES = {t: f"{ROOT}/tables/{t}.csv" for t in ("calibration", "calibration_points", "calibration_fidelity")}
CALIB_OUTPUTS = (list(CALIB_TABLES.values()) + [f"{ROOT}/calibrated.yaml"]
                 + expand(f"{ROOT}/figures/{{fig}}.{{ext}}", fig=["calibration", "calibration_rounds"],
                          ext=["png", "pdf"]))
SEQUENTIAL = campaign.is_sequential(config)
CALIB_ROUNDS = f"{ROOT}/calibration"


def round_file(k):
    return f"{CALIB_ROUNDS}/round~{k}.yaml"


if SEQUENTIAL:
    import sys as _sys
    import yaml as _yaml

    SEQ = campaign.sequential_settings(config)
    _cost = campaign.calibration_cost(config)
    print(f"calibration: sequential design of {SEQ['name']} (log scale, {SEQ['bounds'][0]:g}-{SEQ['bounds'][1]:g}): "
          f"{_cost['rounds']} rounds at most, {_cost['points']} points, {_cost['runs']} runs; planned "
          f"{_cost['core_hours']:.1f} core-hours at the measured throughput (budget {_cost['budget_core_hours']:g}; "
          f"scheduling bound {_cost['scheduled_core_hours']:.1f})", file=_sys.stderr)
    if _cost["core_hours"] > _cost["budget_core_hours"]:
        raise ValueError(f"calibration.design: the plan costs {_cost['core_hours']:.1f} core-hours, over "
                         f"budget_core_hours = {_cost['budget_core_hours']:g}; allowed fewer rounds, points per "
                         "round or cases, or a larger budget")
    CALIB_ROUND_FILES = CALIB_FILES  # round 0's

    def _proposals_on_disk():
        """The round files already written, in order (a gap or a done round ends the list):
        their runs are registered at parse time too, so that a job started afresh (a cluster
        job, a resumed command) finds its scene."""
        out = []
        for k in range(int(SEQ["rounds"])):
            p = Path(round_file(k))
            if not p.exists():
                break
            out.append(_yaml.safe_load(p.read_text()))
            if out[-1].get("done"):
                break
        return out

    def _register(proposals):
        """{path: scene} of the rounds after round 0 that ``proposals`` ask for, and of the
        checks once a proposal ends the design (run at its estimate), added to the scenes rule
        simulate looks up; returns the paths of every run of those rounds and checks."""
        paths = []
        for k, p in enumerate(proposals):
            if p.get("done"):
                break
            files = campaign.sequential_round_files(config, k + 1, p)
            ALL_RUN_SCENES.update(files)
            paths += list(files)
        checks = campaign.sequential_check_files(config, proposals)
        ALL_RUN_SCENES.update(checks)
        return paths + list(checks)

    _register(_proposals_on_disk())

    def _checkpointed_proposals(upto):
        """The proposals of rounds 0 .. upto - 1 from the checkpoint (Snakemake re-evaluates
        the DAG after each round is written)."""
        return [_yaml.safe_load(Path(checkpoints.calibration_round.get(round=k).output.proposal).read_text())
                for k in range(upto)]

    def round_inputs(wildcards):
        """A round's fit reads every run of rounds 0 .. its own (round 0's from the config, the
        others from the earlier rounds' proposals) and those proposals."""
        k = int(wildcards.round)
        proposals = _checkpointed_proposals(k)
        if any(p.get("done") for p in proposals):
            raise ValueError(f"calibration round {k} was asked for, but an earlier round ended the design")
        return {"runs": CALIB_FILES + _register(proposals), "previous": [round_file(j) for j in range(k)]}

    def final_inputs(wildcards):
        """The fit of the last round: the first round whose proposal says done (the tolerance
        met, the rounds or the budget spent), with every run of the rounds up to it and the
        checks' runs at its estimate."""
        proposals = []
        for k in range(int(SEQ["rounds"])):
            proposals = _checkpointed_proposals(k + 1)
            if proposals[-1].get("done"):
                break
        return {"runs": CALIB_FILES + _register(proposals), "rounds": [round_file(j) for j in range(len(proposals))]}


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
        scenes=expected_scenes(CALIB_SCENES),
    script:
        "../scripts/tables.py"


def _no_rounds(wildcards):
    raise ValueError("calibration rounds belong to a sequential design (calibration.design.method: sequential)")


checkpoint calibration_round:
    input:
        unpack(round_inputs if SEQUENTIAL else _no_rounds),
    output:
        proposal=f"{CALIB_ROUNDS}/round~{{round}}.yaml",
    log:
        f"{LOGS}/analyse/calibration_round~{{round}}.log",
    wildcard_constraints:
        round=r"\d+",
    # No code or config params: a round's proposal is the design's history, rerun only when its
    # runs change (or its script: --rerun-triggers mtime keeps the rounds across code changes).
    script:
        "../scripts/calibrate_round.py"


def fit_inputs(wildcards):
    if SEQUENTIAL:
        return final_inputs(wildcards)
    return {"runs": f"{ROOT}/tables/calibration_runs.csv"}


rule calibration_fit:
    input:
        unpack(fit_inputs),
    output:
        parameters=report(CALIB_TABLES["calibration"], caption="../report/tables/calibration.rst",
                          category="Calibration"),
        points=CALIB_TABLES["calibration_points"],
        fidelity=report(CALIB_TABLES["calibration_fidelity"],
                        caption="../report/tables/calibration_fidelity.rst", category="Calibration"),
        preset=f"{ROOT}/calibrated.yaml",
        observations=f"{ROOT}/tables/calibration_observations.csv",
    log:
        f"{LOGS}/analyse/calibration_fit.log",
    params:
        code=ANALYSIS_CODE,
        physics=PHYSICS_CODE,
        config=config,
        command=lambda wc: "snakemake -j2 calibrate --configfile "
        + " ".join(os.path.relpath(str(p)) for p in (workflow.overwrite_configfiles or [])),
    script:
        "../scripts/calibrate.py"


# config/calibrated.yaml is the rule's file, never edited by hand: after snakemake calibrate,
#   snakemake -j1 calibrated_config --configfile <the calibration's config files>
# copies results/<preset>/calibrated.yaml (its header says the command, design, estimate and code).
rule calibrated_config:
    input:
        f"{ROOT}/calibrated.yaml",
    output:
        "config/calibrated.yaml",
    log:
        f"{LOGS}/analyse/calibrated_config.log",
    shell:
        "cp {input} {output} 2> {log}"
