# Helpers and config validation only; each stage lives in its own .smk file.
import hopper_sim
from hopper_sim import campaign
from snakemake.utils import validate

validate(config, schema="../schemas/config.schema.yaml")
campaign.check_all(config)  # every run's scene is valid before any job starts

import json
from pathlib import Path

THESIS_CONFIG = str(Path(workflow.basedir) / "config" / "thesis.yaml")
# Everything a preset makes lives under its own root, logs under logs/<preset>.
ROOT = campaign.results_root(config)
LOGS = f"logs/{config['preset']['name']}"
RUNS = campaign.runs(config)
RUN_SCENES = campaign.run_files(config)  # {path: resolved scene}; the path carries its hash
RUN_FILES = list(RUN_SCENES)
PHYSICS_CODE = campaign.code_fingerprint(*campaign.PHYSICS)
ANALYSIS_CODE = campaign.code_fingerprint(*campaign.ANALYSIS)
FIGURES = ["snapshot", "empty_time", "beverloo", "survival", "tau", "force_chains", "velocity_field"]

wildcard_constraints:
    angle=r"[0-9.]+",
    opening=r"[0-9.e-]+",
    model=r"elastic|plastic",
    seed=r"\d+",
    scene_hash=r"[0-9a-f]{12}",


def snapshot_run():
    snap = config["snapshot"]
    return campaign.run_path(snap, ROOT, campaign.scene_hash(campaign.scene_for(config, **snap)))


def all_outputs():
    return (
        [f"{ROOT}/report.md", f"{ROOT}/tables/runs.csv", f"{ROOT}/tables/beverloo.csv",
         f"{ROOT}/tables/tau.csv"]
        + expand(f"{ROOT}/figures/{{fig}}.{{ext}}", fig=FIGURES, ext=["png", "pdf"])
    )


def run_scene(wildcards, threads=1):
    """The scene of the run a path asks for; refused if the path's hash is not that scene's."""
    scene = campaign.scene_for(config, wildcards.angle, wildcards.opening, wildcards.model,
                               wildcards.seed, threads)
    if campaign.scene_hash(scene) != wildcards.scene_hash:
        raise ValueError(f"a run with scene hash {wildcards.scene_hash} was asked for, but this "
                         f"config gives angle={wildcards.angle} opening={wildcards.opening} "
                         f"model={wildcards.model} seed={wildcards.seed} the scene hash "
                         f"{campaign.scene_hash(scene)}")
    return scene


def run_runtime(wildcards, threads):
    scene = run_scene(wildcards, threads)
    return campaign.runtime_minutes(scene, campaign.scene_dt(scene), threads)


def run_memory(wildcards):
    return campaign.memory_mb(run_scene(wildcards))
