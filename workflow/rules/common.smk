# Helpers and config validation only; each stage lives in its own .smk file.
import hopper_sim
from hopper_sim import campaign, run_file
from hopper_sim.contact.units import NORMAL_LAWS
from hopper_sim.figures import catalogue as figure_catalogue
from snakemake.utils import validate

validate(config, schema="../schemas/config.schema.yaml")

import functools
import json
import os
from pathlib import Path

from hopper_sim.io.run_checks import WORKFLOW_CONFIG_ENV

# The config files of this campaign, for the command a refused run file's message gives
# (io.run_checks.default_remake): its jobs inherit the environment.
os.environ[WORKFLOW_CONFIG_ENV] = json.dumps(
    {"preset": config["preset"]["name"], "configfiles": [str(f) for f in workflow.configfiles]})

THESIS_CONFIG = str(Path(workflow.basedir) / "config" / "thesis.yaml")
# Everything a preset makes lives under its own root, logs under logs/<preset>.
ROOT = campaign.results_root(config)
LOGS = f"logs/{config['preset']['name']}"
RUNS = campaign.runs(config)
# {path: resolved scene}; the path carries its hash. Resolving them checks every run's scene
# before any job starts: a bad value fails the whole workflow, naming the run.
RUN_SCENES = campaign.run_files(config)
RUN_FILES = list(RUN_SCENES)
# The jam-probability study's runs: same layout and identity rules, their own scene.
JAM_SCENES = campaign.jamming_run_files(config)
JAM_FILES = list(JAM_SCENES)
# The release-policy study's runs: the same, with each policy's jam: keys.
RELEASE_SCENES = campaign.release_run_files(config)
RELEASE_FILES = list(RELEASE_SCENES)
# The full-size study's runs: the thesis' own scene at the quoted cases.
FULL_SIZE_SCENES = campaign.full_size_run_files(config)
FULL_SIZE_FILES = list(FULL_SIZE_SCENES)
ALL_RUN_SCENES = {**RUN_SCENES, **JAM_SCENES, **RELEASE_SCENES, **FULL_SIZE_SCENES}
PHYSICS_CODE = campaign.code_fingerprint(*campaign.PHYSICS)
ANALYSIS_CODE = campaign.code_fingerprint(*campaign.ANALYSIS)
# The figures each part of a preset draws, from the one catalogue (hopper_sim.figures.catalogue).
FIGURES = [f.name for f in figure_catalogue.FIGURES if f.study == "grid"]
# What the jamming study makes (nothing when the preset has no jamming: key).
JAM_TABLES = {t: f"{ROOT}/tables/{t}.csv" for t in ("jam_probability", "jamming_tau", "jamming_flow_laws")
              } if JAM_FILES else {}
JAM_FIGURES = [f.name for f in figure_catalogue.FIGURES if f.study == "jamming"] if JAM_FILES else []
JAM_OUTPUTS = list(JAM_TABLES.values()) + expand(f"{ROOT}/figures/{{fig}}.{{ext}}", fig=JAM_FIGURES,
                                                  ext=["png", "pdf"])
# What the release-policy study makes (nothing when the preset has no release_study: key).
RELEASE_RUNS = f"{ROOT}/tables/release_study_runs.csv"
RELEASE_TABLE = [f"{ROOT}/tables/release_study.csv"] if RELEASE_FILES else []
RELEASE_OUTPUTS = RELEASE_TABLE + (expand(f"{ROOT}/figures/release_study.{{ext}}", ext=["png", "pdf"])
                                   if RELEASE_FILES else [])
# The full-size study's table (nothing when the preset has no full_size: key).
FULL_SIZE_TABLE = [f"{ROOT}/tables/full_size_runs.csv"] if FULL_SIZE_FILES else []

wildcard_constraints:
    angle=r"[0-9.]+",
    opening=r"[0-9.e-]+",
    model="|".join(NORMAL_LAWS),  # the normal laws of contact.units
    seed=r"\d+",
    scene_hash=r"[0-9a-f]{12}",


def expected_scenes(scenes):
    """A tables rule's params: what each run must have been made with, checked against its file:
    the scenes as they decide the result (a checkpoint interval or thread count changes no table)
    and as sorted JSON, so that the order of keys in a config file does not count as a change."""
    return json.dumps({p: campaign.result_scene(s) for p, s in scenes.items()}, sort_keys=True)


def study_target(key, target, files, outputs):
    """The input function of a study's own target (snakemake -j2 TARGET): the study's outputs, or,
    where the preset has no such key, an error that names the key and where it is documented."""

    def inputs(wildcards=None):
        if not files:
            raise ValueError(f"this preset has no {key}: key, so the {target} target has nothing to "
                             f"run; add one (config/README.md, '{key}')")
        return outputs

    return inputs


def snapshot_run():
    snap = config["snapshot"]
    return campaign.run_path(snap, ROOT, campaign.scene_hash(campaign.scene_for(config, **snap)))


def all_outputs():
    return (
        [f"{ROOT}/report.md", f"{ROOT}/tables/runs.csv", f"{ROOT}/tables/beverloo.csv", f"{ROOT}/tables/arches.csv",
         f"{ROOT}/tables/tau.csv", f"{ROOT}/tables/flow_laws.csv", f"{ROOT}/tables/avalanche_tail.csv"]
        + expand(f"{ROOT}/figures/{{fig}}.{{ext}}", fig=FIGURES, ext=["png", "pdf"])
        + [f"{ROOT}/figures/snapshot.mp4"]
        + JAM_OUTPUTS
        + RELEASE_OUTPUTS
        + FULL_SIZE_TABLE
    )


def wildcard_run_path(wildcards):
    """The run file a simulate job's wildcards name."""
    run = dict(angle=wildcards.angle, opening=wildcards.opening, model=wildcards.model,
               seed=wildcards.seed)
    return campaign.run_path(run, ROOT, wildcards.scene_hash)


def run_scene(wildcards, threads=1):
    """The scene of the run a path asks for (grid, survival, snapshot, jamming, release-study or
    full-size run); refused
    if no run of this config has that path, i.e. that scene hash."""
    path = wildcard_run_path(wildcards)
    if path not in ALL_RUN_SCENES:
        known = sorted(p for p in ALL_RUN_SCENES if p.rsplit("/", 1)[0] == path.rsplit("/", 1)[0])
        raise ValueError(f"a run with scene hash {wildcards.scene_hash} was asked for, but this "
                         f"config gives angle={wildcards.angle} opening={wildcards.opening} "
                         f"model={wildcards.model} seed={wildcards.seed} "
                         + (f"the scene hash(es) {', '.join(p[-15:-3] for p in known)}" if known
                            else "no run"))
    return dict(ALL_RUN_SCENES[path], threads=int(threads))


def run_runtime(wildcards, threads):
    scene = run_scene(wildcards, threads)
    return campaign.runtime_minutes(scene, campaign.scene_dt(scene), threads)


def run_memory(wildcards):
    return campaign.memory_mb(run_scene(wildcards))



def run_priority(wildcards):
    """1 for the first run of each compiled kernel version (run_file.kernel_variant), so
    that a campaign's first jobs compile different versions side by side; 0 for the rest, which
    wait for their version's compile (run_file.warm_kernels) rather than repeat it."""
    return int(wildcard_run_path(wildcards) in first_run_of_each_kernel())


@functools.cache  # called once per job; ALL_RUN_SCENES is complete by then (calibrate.smk adds to it)
def first_run_of_each_kernel():
    first = {}
    for path, scene in sorted(ALL_RUN_SCENES.items()):
        first.setdefault(run_file.kernel_variant(scene), path)
    return frozenset(first.values())
