# Helpers and config validation only; each stage lives in its own .smk file.
import hopper_sim
from hopper_sim import campaign
from snakemake.utils import validate

validate(config, schema="../schemas/config.schema.yaml")
campaign.check_all(config)  # every run's scene is valid before any job starts

from pathlib import Path

THESIS_CONFIG = str(Path(workflow.basedir) / "config" / "thesis.yaml")
RUNS = campaign.runs(config)
RUN_FILES = [campaign.run_path(r) for r in RUNS]
PHYSICS_CODE = campaign.code_fingerprint(*campaign.PHYSICS)
ANALYSIS_CODE = campaign.code_fingerprint(*campaign.ANALYSIS)
FIGURES = ["snapshot", "empty_time", "beverloo", "survival", "tau", "force_chains", "velocity_field"]

wildcard_constraints:
    angle=r"[0-9.]+",
    opening=r"[0-9.e-]+",
    model=r"elastic|plastic",
    seed=r"\d+",


def snapshot_run():
    return campaign.run_path(config["snapshot"])


def all_outputs():
    return (
        ["results/report.md", "results/tables/runs.csv", "results/tables/beverloo.csv",
         "results/tables/tau.csv"]
        + expand("results/figures/{fig}.{ext}", fig=FIGURES, ext=["png", "pdf"])
    )


def run_scene(wildcards, threads=1):
    return campaign.scene_for(config, wildcards.angle, wildcards.opening, wildcards.model,
                              wildcards.seed, threads)


def run_runtime(wildcards, threads):
    scene = run_scene(wildcards, threads)
    return campaign.runtime_minutes(scene, campaign.scene_dt(scene), threads)


def run_memory(wildcards):
    return campaign.memory_mb(run_scene(wildcards))
