"""The Snakemake workflow: presets dry-run, a micro campaign runs every rule end to end."""

import re
import subprocess
import sys
from pathlib import Path

import netCDF4
import pandas as pd
import pytest
import yaml

from hopper_sim import campaign
from hopper_sim.fingerprint import scene_hash

ROOT = Path(__file__).resolve().parents[1]
MICRO = ROOT / "tests" / "data" / "micro.yaml"


def snakemake(workdir, *args, check=True):
    cmd = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "--directory", str(workdir), *args]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    if check and res.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}")
    return res


def job_counts(output):
    """The 'Job stats' table of a (dry) run: {rule: count}."""
    table = output.split("Job stats:")[1].split("total")[0]
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)$", table, re.M)}


@pytest.mark.parametrize("preset", ["config.yaml", "thesis.yaml"])
def test_presets_dry_run(preset, tmp_path):
    cfg = yaml.safe_load((ROOT / "config" / preset).read_text())
    res = snakemake(tmp_path, "-n", "--configfile", str(ROOT / "config" / preset))
    counts = job_counts(res.stdout)
    assert counts["simulate"] == len(campaign.runs(cfg))
    assert counts["report"] == 1 and counts["beverloo"] == 1
    assert all(counts[f"figure_{f}"] == 1 for f in
               ("snapshot", "empty_time", "beverloo", "survival", "tau", "force_chains", "velocity_field"))


def test_slurm_profile_dry_run(tmp_path):
    res = snakemake(tmp_path, "-n", "--profile", str(ROOT / "profiles" / "slurm"), "--configfile",
                    str(ROOT / "config" / "thesis.yaml"))
    assert job_counts(res.stdout)["simulate"] == 128
    # Full-size runs ask for more time than the default, estimated from the scene.
    runtimes = [int(x) for x in re.findall(r"runtime=(\d+)", res.stdout)]
    assert max(runtimes) > 30


def test_bad_workflow_config_fails_before_any_job(tmp_path):
    cfg = yaml.safe_load(MICRO.read_text())
    cfg["grid"]["angles"] = [95]
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(cfg))
    res = snakemake(tmp_path, "-n", "--configfile", str(bad), check=False)
    out = res.stdout + res.stderr
    assert res.returncode != 0 and "95" in out and "angles" in out
    cfg = yaml.safe_load(MICRO.read_text())
    cfg["grid"]["openings"] = [0.5]  # wider than the 10 cm container
    bad.write_text(yaml.safe_dump(cfg))
    res = snakemake(tmp_path, "-n", "--configfile", str(bad), check=False)
    assert res.returncode != 0 and "hopper.opening" in res.stdout + res.stderr


@pytest.fixture(scope="module")
def micro(tmp_path_factory):
    work = tmp_path_factory.mktemp("micro")
    snakemake(work, "-j2", "--configfile", str(MICRO))
    return work


def test_micro_campaign_writes_every_output(micro):
    res = micro / "results" / "micro"  # the preset's own root
    runs = pd.read_csv(res / "tables" / "runs.csv")
    cfg = yaml.safe_load(MICRO.read_text())
    assert len(runs) == len(campaign.runs(cfg))
    for path, scene in campaign.run_files(cfg).items():
        with netCDF4.Dataset(micro / path) as nc:
            assert nc.variables["exit_time"].units == "s"
            assert nc.getncattr("scene_hash") == scene_hash(scene) and scene_hash(scene) in path
    for fig in ("snapshot", "empty_time", "beverloo", "survival", "tau", "force_chains", "velocity_field"):
        assert (res / "figures" / f"{fig}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (res / "figures" / f"{fig}.pdf").read_bytes()[:5] == b"%PDF-"
    bev = pd.read_csv(res / "tables" / "beverloo.csv")
    assert {"ours", "experiment", "thesis"} <= set(bev.source)
    report = (res / "report.md").read_text()
    for section in ("Empty time and jams", "Beverloo fits", "survival of flow intervals", "Run costs",
                    "What this preset leaves out", "full thesis preset"):
        assert section in report
    assert not list(micro.rglob("*.tmp"))


def test_micro_campaign_html_report(micro):
    snakemake(micro, "--configfile", str(MICRO), "--report", "results/micro/report.html")
    html = (micro / "results" / "micro" / "report.html").read_text(errors="replace")
    assert "<html" in html.lower() and "force_chains" in html


def variant(tmp_path, edit):
    cfg = yaml.safe_load(MICRO.read_text())
    edit(cfg)
    path = tmp_path / "variant.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_a_scene_change_reruns_every_run_it_touches_and_nothing_else(micro, tmp_path):
    n_runs = len(campaign.runs(yaml.safe_load(MICRO.read_text())))
    # A key of every run's scene: every simulation is rerun (none of the old files matches).
    changed = variant(tmp_path, lambda c: c["scene"].setdefault("friction", {}).update(particle=0.1))
    assert job_counts(snakemake(micro, "-n", "--configfile", str(changed)).stdout)["simulate"] == n_runs
    # One more grid value: only its runs.
    wider = variant(tmp_path, lambda c: c["grid"]["openings"].append(0.036))
    counts = job_counts(snakemake(micro, "-n", "--configfile", str(wider)).stdout)
    assert counts["simulate"] == 1 and counts["tables"] == 1
    # The thread count is no part of a run's identity: no simulation to rerun (the report,
    # which prints the config, is remade).
    threads = variant(tmp_path, lambda c: c.update(threads_per_run=2))
    res = snakemake(micro, "-n", "--configfile", str(threads)).stdout
    assert "Nothing to be done" in res or "simulate" not in job_counts(res)


def test_another_presets_runs_are_never_taken_for_this_ones(micro, tmp_path):
    other = variant(tmp_path, lambda c: c["preset"].update(name="other"))
    counts = job_counts(snakemake(micro, "-n", "--configfile", str(other)).stdout)
    assert counts["simulate"] == len(campaign.runs(yaml.safe_load(MICRO.read_text())))


def test_a_run_file_of_another_scene_is_refused_by_the_analysis(micro, tmp_path):
    import shutil

    files = campaign.run_files(yaml.safe_load(MICRO.read_text()))
    paths = sorted(files)
    target, intruder = micro / paths[0], micro / paths[1]
    keep = tmp_path / "keep.nc"
    shutil.copy2(target, keep)
    try:
        shutil.copy(intruder, target)  # newer than runs.csv: the tables rule reruns on it
        res = snakemake(micro, "-j1", "--configfile", str(MICRO), check=False)
        out = res.stdout + res.stderr
        assert res.returncode != 0
        assert f"{paths[0]}: scene key" in out and "in the file but" in out
    finally:
        shutil.copy2(keep, target)
        snakemake(micro, "-j2", "--configfile", str(MICRO))  # remakes the refused tables


def test_adding_a_seed_reruns_only_the_new_run_and_aggregates(micro, tmp_path):
    assert "Nothing to be done" in snakemake(micro, "-n", "--configfile", str(MICRO)).stdout
    cfg = yaml.safe_load(MICRO.read_text())
    cfg["grid"]["seeds"] = [0, 1]  # adds seed 1 for the openings that do not have it yet
    more = tmp_path / "more.yaml"
    more.write_text(yaml.safe_dump(cfg))
    counts = job_counts(snakemake(micro, "-n", "--configfile", str(more)).stdout)
    assert counts["simulate"] == 2  # 0.032 and 0.04 m; 0.026 m seed 1 exists (survival study)
    assert counts["tables"] == 1 and counts["report"] == 1
