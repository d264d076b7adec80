"""The Snakemake workflow: presets dry-run, a micro campaign runs every rule end to end."""

import re
import subprocess
import sys
from pathlib import Path

import netCDF4
import numpy as np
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


FIGURES = ("snapshot", "empty_time", "beverloo", "survival", "tau", "mean_avalanche", "avalanche_sizes",
           "force_chains", "velocity_field")


@pytest.mark.parametrize("preset", ["config.yaml", "thesis.yaml"])
def test_presets_dry_run(preset, tmp_path):
    cfg = yaml.safe_load((ROOT / "config" / preset).read_text())
    res = snakemake(tmp_path, "-n", "--configfile", str(ROOT / "config" / preset))
    counts = job_counts(res.stdout)
    jamming = campaign.jamming_run_files(cfg)
    release = campaign.release_run_files(cfg)
    full = campaign.full_size_run_files(cfg)
    assert jamming and release  # both presets carry a jam-probability and a release-policy study
    assert counts["simulate"] == len(set(campaign.run_files(cfg)) | set(jamming) | set(release) | set(full))
    if preset == "config.yaml":  # the quick preset runs the quoted 60 deg / 4.5 cm case at full size
        assert counts["full_size_tables"] == 1 and len(full) == 2
        assert all(sc["particles"]["count"] == 8750 and sc["container"]["width"] == 0.43 for sc in full.values())
    assert counts["release_study_summary"] == 1 and counts["figure_release_study"] == 1
    assert counts["report"] == 1 and counts["beverloo"] == 1 and counts["flow_laws"] == 1
    assert counts["jam_probability"] == 1 and counts["figure_jam_probability"] == 1
    assert all(counts[f"figure_{f}"] == 1 for f in FIGURES)
    assert counts["movie_snapshot"] == 1


def test_full_size_calibration_overlay_dry_run(tmp_path):
    """config/calibrate_full_size.yaml read after config/thesis.yaml: every designed run is the
    thesis' container and fill with plates that carry the wedge's load only, in its own folder."""
    presets = [ROOT / "config" / "thesis.yaml", ROOT / "config" / "calibrate_full_size.yaml"]
    res = snakemake(tmp_path, "-n", "calibrate", "--configfile", *map(str, presets))
    from snakemake.utils import update_config  # how Snakemake lays a second configfile on the first

    cfg = yaml.safe_load(presets[0].read_text())
    update_config(cfg, yaml.safe_load(presets[1].read_text()))
    scenes = campaign.calibration_run_files(cfg)
    assert job_counts(res.stdout)["simulate"] == len(scenes) == 104
    assert all(sc["particles"]["count"] == 8750 and sc["container"]["width"] == 0.43 for sc in scenes.values())
    design = [sc for sc in scenes.values() if sc["particles"]["shape"] == "disk"]
    assert len(design) == 96 and all(sc["plates"]["load"] == 0.0 and sc["plates"]["wedge"] == 0.1 for sc in design)
    assert all(path.startswith("results/thesis_full_size/") for path in scenes)
    assert "results/thesis_full_size/calibrated.yaml" in res.stdout


def test_sequential_calibration_overlay_dry_run(tmp_path):
    """config/calibrate_sequential.yaml read after config/thesis.yaml: round 0's runs, the
    checkpoint of round 0 and the fit resolve; the plan and its cost are printed."""
    presets = [ROOT / "config" / "thesis.yaml", ROOT / "config" / "calibrate_sequential.yaml"]
    res = snakemake(tmp_path, "-n", "calibrate", "--configfile", *map(str, presets))
    counts = job_counts(res.stdout)
    assert counts["simulate"] == 8 and counts["calibration_round"] == 1 and counts["calibration_fit"] == 1
    assert "results/thesis_sequential/calibration/round~0.yaml" in res.stdout
    line = next(x for x in res.stderr.splitlines() if x.startswith("calibration: sequential design"))
    hours = float(re.search(r"planned ([0-9.]+) core-hours", line).group(1))
    assert "plates.wedge" in line and "3 rounds at most, 5 points, 21 runs" in line and hours <= 12


def test_slurm_profile_dry_run(tmp_path):
    res = snakemake(tmp_path, "-n", "--profile", str(ROOT / "profiles" / "slurm"), "--configfile",
                    str(ROOT / "config" / "thesis.yaml"))
    cfg = yaml.safe_load((ROOT / "config" / "thesis.yaml").read_text())
    studies = set(campaign.jamming_run_files(cfg)) | set(campaign.release_run_files(cfg))
    assert job_counts(res.stdout)["simulate"] == len(set(campaign.run_files(cfg)) | studies)
    assert len(campaign.run_files(cfg)) == 128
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
    cfg = yaml.safe_load(MICRO.read_text())
    cfg["jamming"] = dict(JAMMING, openings_over_d=[-2.5])
    bad.write_text(yaml.safe_dump(cfg))
    res = snakemake(tmp_path, "-n", "--configfile", str(bad), check=False)
    out = res.stdout + res.stderr
    assert res.returncode != 0 and "-2.5" in out and "openings_over_d" in out
    cfg["jamming"] = dict(JAMMING, openings_over_d=[30])  # 18 cm, wider than the 10 cm container
    bad.write_text(yaml.safe_dump(cfg))
    res = snakemake(tmp_path, "-n", "--configfile", str(bad), check=False)
    assert res.returncode != 0 and "jamming run angle=60 D/d=30 seed=0: hopper.opening" in res.stdout + res.stderr


# A tiny release-policy study: the micro scene at one narrow opening, taps against kicks.
RELEASE = dict(scene=dict(container=dict(width=0.10, height=0.20), particles=dict(count=120),
                          time=dict(max_time=10.0), jam=dict(window=0.15),
                          output=dict(frames_per_second=0, force_times=[], forces_at_jams=0)),
               angles=[60], openings=[0.02], seeds=2, model="plastic",
               releases=[dict(release="tap"), dict(release="kick", kick_speed=0.1)])


def write_preset(tmp_path, cfg, name):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(cfg))
    return path


def with_study(tmp_path, key, study):
    """The micro preset with a study section (jamming, release_study, full_size, calibration): (cfg, path)."""
    cfg = yaml.safe_load(MICRO.read_text())
    cfg[key] = study
    return cfg, write_preset(tmp_path, cfg, f"{key}.yaml")


def test_the_release_study_runs_each_policy_and_compares_it_with_the_first(tmp_path):
    cfg, preset = with_study(tmp_path, "release_study", RELEASE)
    counts = job_counts(snakemake(tmp_path, "-n", "release_study", "--configfile", str(preset)).stdout)
    assert counts["simulate"] == 4 and "tables" not in counts  # only the study's runs
    snakemake(tmp_path, "-j2", "release_study", "--configfile", str(preset))
    root = tmp_path / "results" / "micro"
    runs = pd.read_csv(root / "tables" / "release_study_runs.csv")
    table = pd.read_csv(root / "tables" / "release_study.csv")
    order = campaign.release_order(cfg)
    assert order[0].startswith("tap 90 deg 0.05 m/s") and order[1].startswith("kick 0.1 m/s")
    assert table.release.tolist() == order and (table.runs == 2).all()
    assert sorted(runs.release.unique()) == sorted(order)
    ref = table.iloc[0]
    assert ref.empty_time_change == pytest.approx(0.0) or not ref.emptied
    # The change is against the reference on the same case, from the runs themselves.
    kick = runs[(runs.release == order[1]) & runs.emptied].empty_time.mean()
    tap = runs[(runs.release == order[0]) & runs.emptied].empty_time.mean()
    if ref.emptied and table.iloc[1].emptied:
        assert table.iloc[1].empty_time_change == pytest.approx(kick / tap - 1)
    assert (runs.release_energy_max <= 0.5 + 1e-9).all()
    assert (root / "figures" / "release_study.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # A policy that is not one is refused before any job, naming it.
    cfg["release_study"] = dict(RELEASE, releases=[dict(release="hammer"), dict(release="tap")])
    preset.write_text(yaml.safe_dump(cfg))
    res = snakemake(tmp_path, "-n", "release_study", "--configfile", str(preset), check=False)
    out = res.stdout + res.stderr
    assert res.returncode != 0 and "release_study.releases[0]" in out and "jam.release = 'hammer'" in out
    res = snakemake(tmp_path, "-n", "release_study", "--configfile", str(MICRO), check=False)
    assert res.returncode != 0 and "no release_study: key" in res.stdout + res.stderr


# A tiny full-size study: the quoted 60 deg / 4.5 cm case, here on a small scene of its own.
FULL_SIZE = dict(scene=dict(container=dict(width=0.12, height=0.20), particles=dict(count=120),
                            time=dict(max_time=10.0), jam=dict(window=0.15),
                            output=dict(frames_per_second=0, force_times=[], forces_at_jams=0)),
                 cases=[dict(angle=60, opening=0.045)], models=["plastic", "elastic"], seeds=1)


def test_the_full_size_study_runs_the_thesis_scene_not_the_presets(tmp_path):
    from hopper_sim.report import full_size_section

    # Without a scene of its own it is the thesis scene: the preset's scaled-down scene: stays out.
    cfg = dict(yaml.safe_load(MICRO.read_text()),
               full_size=dict(cases=[dict(angle=60, opening=0.045)], models=["plastic", "elastic"], seeds=[0]))
    scenes = list(campaign.full_size_run_files(cfg).values())
    assert [sc["material"]["model"] for sc in scenes] == ["plastic", "elastic"]
    assert all(sc["particles"]["count"] == 8750 and sc["container"]["width"] == 0.43
               and sc["hopper"]["angle"] == 60 and sc["hopper"]["opening"] == 0.045 for sc in scenes)
    cfg, preset = with_study(tmp_path, "full_size", FULL_SIZE)
    counts = job_counts(snakemake(tmp_path, "-n", "full_size", "--configfile", str(preset)).stdout)
    assert counts["simulate"] == 2 and "tables" not in counts and "report" not in counts
    snakemake(tmp_path, "-j2", "full_size", "--configfile", str(preset))
    runs = pd.read_csv(tmp_path / "results" / "micro" / "tables" / "full_size_runs.csv")
    assert sorted(runs.model) == ["elastic", "plastic"] and (runs.particles == 120).all()
    assert runs.particle_steps_per_second.gt(0).all()
    text = "\n".join(full_size_section(runs))
    for model, thesis_dem in (("plastic", "12.5"), ("elastic", "13.17")):  # docs/model.md#thesis-numbers, thesis section 5.2
        row = next(line for line in text.splitlines() if f"| {model} " in line)
        assert "15.87" in row and thesis_dem in row
        assert f"{runs.set_index('model').empty_time[model]:.4g}"[:4] in row
    res = snakemake(tmp_path, "-n", "full_size", "--configfile", str(MICRO), check=False)
    assert res.returncode != 0 and "no full_size: key" in res.stdout + res.stderr


@pytest.fixture(scope="module")
def micro(tmp_path_factory):
    work = tmp_path_factory.mktemp("micro")
    snakemake(work, "-j2", "--configfile", str(MICRO))
    return work


# A tiny jam-probability study: 60 disks in the micro container, runs that end at their first jam.
JAMMING = dict(scene=dict(container=dict(width=0.10, height=0.20),
                          particles=dict(count=60, shape="disk", diameters=[0.006], fractions=[1.0]),
                          material=dict(model="elastic"),
                          jam=dict(release="none"), time=dict(max_time=10.0),
                          output=dict(frames_per_second=0, force_times=[], forces_at_jams=0)),
               angles=[60], openings_over_d=[2.0, 5.0], seeds=3)


# A tiny sub-model study: the micro box at 15 and 60 deg, the reference and a rolling spring.
MODEL_STUDY = dict(scene=dict(container=dict(width=0.10, height=0.20), particles=dict(count=60),
                              time=dict(max_time=5.0), output=dict(frames_per_second=0, force_times=[],
                                                                  forces_at_jams=0)),
                   angles=[15, 60], openings=[0.04], seeds=1,
                   variants=[{}, {"name": "rolling", "scene": {"rolling": {"model": "epsd2", "friction": 0.2}}}])


def test_the_model_study_target_runs_its_variants_and_writes_the_angle_ratio(micro, tmp_path):
    import shutil

    work = tmp_path / "work"  # a copy of the micro campaign: its report gains the study's section
    shutil.copytree(micro, work, symlinks=True)
    cfg, preset = with_study(tmp_path, "model_study", MODEL_STUDY)
    counts = job_counts(snakemake(work, "-n", "model_study", "--configfile", str(preset)).stdout)
    assert counts["simulate"] == 4 and counts["model_study_summary"] == 1 and counts["figure_model_study"] == 1
    snakemake(work, "-j2", "model_study", "--configfile", str(preset))
    root = work / "results" / "micro"
    t = pd.read_csv(root / "tables" / "model_study.csv")
    assert t.variant.tolist() == ["reference", "rolling"] and (t.angle_low == 15).all() and (t.angle_high == 60).all()
    assert np.isfinite(t.experiment_ratio).all() and (t.runs_low == 1).all()
    assert (root / "figures" / "model_study.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    counts = job_counts(snakemake(work, "-n", "--configfile", str(preset)).stdout)
    assert "simulate" not in counts and counts["report"] == 1  # the grid's runs are the campaign's
    snakemake(work, "-j2", "--configfile", str(preset))
    assert "## Which sub-model moves the angle dependence" in (root / "report.md").read_text()
    res = snakemake(work, "-n", "model_study", "--configfile", str(MICRO), check=False)
    assert res.returncode != 0 and "no model_study: key" in res.stdout + res.stderr


def test_the_jamming_target_runs_its_study_and_writes_j_with_intervals(tmp_path):
    cfg, preset = with_study(tmp_path, "jamming", JAMMING)
    counts = job_counts(snakemake(tmp_path, "-n", "jamming", "--configfile", str(preset)).stdout)
    assert counts["simulate"] == 6 and "tables" not in counts  # only the study's runs
    snakemake(tmp_path, "-j2", "jamming", "--configfile", str(preset))
    table = pd.read_csv(tmp_path / "results" / "micro" / "tables" / "jam_probability.csv")
    assert table.D_over_d.tolist() == pytest.approx([2.0, 5.0]) and (table.runs == 3).all()
    assert ((table.J_lo <= table.J) & (table.J <= table.J_hi)).all()
    assert (table.jammed + table.emptied + table.undecided == table.runs).all()
    for path in campaign.jamming_run_files(cfg):  # the campaign's run layout, scene hash in the name
        assert (tmp_path / path).exists() and "/runs/angle~60/opening~" in path
    png = tmp_path / "results" / "micro" / "figures" / "jam_probability.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # A preset without a study says so.
    res = snakemake(tmp_path, "-n", "jamming", "--configfile", str(MICRO), check=False)
    assert res.returncode != 0 and "no jamming: key" in res.stdout + res.stderr


# A tiny calibration: one free parameter, 3 design points, 1 seed, 15 and 60 deg at 2 openings,
# 60 particles in the micro container; with the reference runs of the thesis' model, 16 runs.
CALIBRATION = dict(scene=dict(container=dict(width=0.10, height=0.20), particles=dict(count=60),
                              time=dict(max_time=4.0), jam=dict(window=0.15, max_failed_kicks=3),
                              output=dict(frames_per_second=0, force_times=[], forces_at_jams=0)),
                   parameters={"friction.particle": [0.2, 0.9]}, design=dict(points=3, seed=0), seeds=1,
                   angles=[15, 60], openings=[0.035, 0.045], bootstrap=20)


def test_the_calibrate_target_fits_and_writes_a_preset_that_runs(tmp_path):
    from snakemake.utils import validate

    cfg, preset = with_study(tmp_path, "calibration", CALIBRATION)
    counts = job_counts(snakemake(tmp_path, "-n", "calibrate", "--configfile", str(preset)).stdout)
    assert counts["simulate"] == 16 and "tables" not in counts and "report" not in counts
    snakemake(tmp_path, "-j2", "calibrate", "--configfile", str(preset))
    root = tmp_path / "results" / "micro"
    for path in campaign.calibration_run_files(cfg):  # campaign runs: layout and scene hash
        assert (tmp_path / path).exists()
    par = pd.read_csv(root / "tables" / "calibration.csv").set_index("fit")
    assert sorted(par.index) == ["all", "holdout"] and (par.parameter == "friction.particle").all()
    assert ((0.2 <= par.estimate) & (par.estimate <= 0.9) & (par.lo <= par.estimate + 1e-9)
            & (par.estimate <= par.hi + 1e-9)).all()
    pts = pd.read_csv(root / "tables" / "calibration_points.csv")
    assert len(pts) == 8 and pts.residual.to_numpy() == pytest.approx((pts.target - pts.prediction).to_numpy())
    ho = pts[pts.fit == "holdout"]
    assert ho.fitted.tolist() == [a == 15.0 for a in ho.angle]
    fid = pd.read_csv(root / "tables" / "calibration_fidelity.csv")
    assert {"experiment", "thesis", "reference", "calibrated", "holdout"} <= set(fid.source)
    assert (root / "figures" / "calibration.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The calibrated preset: the micro preset with the estimate, valid, and a campaign of its own.
    out = yaml.safe_load((root / "calibrated.yaml").read_text())
    assert "calibration" not in out and out["preset"]["name"] == "calibrated"
    assert out["scene"]["friction"]["particle"] == pytest.approx(par.loc["all", "estimate"], rel=1e-3)
    assert out["grid"]["models"] == ["plastic"] and out["grid"]["openings"] == cfg["grid"]["openings"]
    validate(out, str(ROOT / "workflow" / "schemas" / "config.schema.yaml"))
    campaign.check_all(out)
    calibrated = tmp_path / "calibrated.yaml"
    calibrated.write_text((root / "calibrated.yaml").read_text())
    counts = job_counts(snakemake(tmp_path, "-n", "--configfile", str(calibrated)).stdout)
    assert counts["simulate"] == len(campaign.run_files(out)) and counts["report"] == 1
    res = snakemake(tmp_path, "-n", "calibrate", "--configfile", str(MICRO), check=False)
    assert res.returncode != 0 and "no calibration: key" in res.stdout + res.stderr


def test_micro_campaign_writes_every_output(micro):
    res = micro / "results" / "micro"  # the preset's own root
    runs = pd.read_csv(res / "tables" / "runs.csv")
    cfg = yaml.safe_load(MICRO.read_text())
    assert len(runs) == len(campaign.runs(cfg))
    for path, scene in campaign.run_files(cfg).items():
        with netCDF4.Dataset(micro / path) as nc:
            assert nc.variables["exit_time"].units == "s"
            assert nc.getncattr("scene_hash") == scene_hash(scene) and scene_hash(scene) in path
    for fig in FIGURES:
        assert (res / "figures" / f"{fig}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (res / "figures" / f"{fig}.pdf").read_bytes()[:5] == b"%PDF-"
    # The snapshot case's movie: one movie frame per frame of its run, linked from the report.
    from hopper_sim.figures.movie import probe

    snap = campaign.run_path(cfg["snapshot"], campaign.results_root(cfg),
                             scene_hash(campaign.scene_for(cfg, **cfg["snapshot"])))
    with netCDF4.Dataset(micro / snap) as nc:
        assert nc.Conventions == "AMBER"
        frames = nc.dimensions["frame"].size
    movie = probe(res / "figures" / "snapshot.mp4")
    assert movie["frames"] == frames >= 2 and movie["codec"] == "h264"
    bev = pd.read_csv(res / "tables" / "beverloo.csv")
    assert {"ours", "experiment", "thesis"} <= set(bev.source)
    report = (res / "report.md").read_text()
    assert "](figures/snapshot.mp4)" in report
    for section in ("Empty time and jams", "Beverloo fits", "survival of flow intervals", "Run costs",
                    "What this preset leaves out", "full thesis preset", "power law against the exponential law",
                    "Avalanche sizes"):
        assert section in report
    laws = pd.read_csv(res / "tables" / "flow_laws.csv")
    assert set(laws.quantity) <= {"tau", "s"} and set(laws.law) <= {"power", "exponential k=2", "exponential k free"}
    intervals = pd.read_csv(res / "tables" / "intervals.csv")
    assert intervals.particles.sum() <= runs.particles.sum() - runs.residual.sum()  # exits, each counted once
    assert not list(micro.rglob("*.tmp"))


def test_micro_campaign_html_report(micro):
    snakemake(micro, "--configfile", str(MICRO), "--report", "results/micro/report.html")
    html = (micro / "results" / "micro" / "report.html").read_text(errors="replace")
    assert "<html" in html.lower() and "force_chains" in html
    # The numbers travel with it: every table of report.md is a report item, its data embedded.
    import base64

    tables = micro / "results" / "micro" / "tables"
    for name in ("runs", "beverloo", "tau", "tau_law", "flow_laws", "avalanche_tail"):
        data = base64.b64encode((tables / f"{name}.csv").read_bytes()).decode()
        assert f"{name}.csv" in html and data[:60] in html, name
    assert "report.md" in html
    assert "snapshot.mp4" in html  # the movie is a report item (download), beside the snapshot


def variant(tmp_path, edit):
    cfg = yaml.safe_load(MICRO.read_text())
    edit(cfg)
    return write_preset(tmp_path, cfg, "variant.yaml")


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


def test_a_key_that_changes_no_result_reruns_no_analysis(micro, tmp_path):
    # A checkpoint interval decides no result, and a copy of the preset with its keys in another
    # order (yaml.safe_dump sorts them) is the same preset: no simulation, table or fit reruns.
    slower = variant(tmp_path, lambda c: c["scene"].setdefault("output", {}).update(checkpoint_interval=7))
    out = snakemake(micro, "-n", "--configfile", str(slower)).stdout
    counts = job_counts(out) if "Job stats:" in out else {}
    assert not {"simulate", "tables", "survival", "beverloo", "flow_laws"} & set(counts), out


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
        # the remake hint names this campaign's config file and the file itself, not the default's
        assert f"remake it with: rm {paths[0]} && snakemake -j2 --configfile {MICRO} {paths[0]}" in out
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


# A tiny sequential calibration: friction on a log scale, 60 deg at a windowed and a whole
# opening, two rounds (2 values, then 1), and a check at 30 deg run once at the estimate: 7 runs
# of 60 particles.
SEQUENTIAL = dict(CALIBRATION, parameters={"friction.particle": [0.1, 0.9]}, angles=[60], openings=[0.025, 0.045],
                  checks=[{"angle": 30, "opening": 0.045}],
                  design=dict(method="sequential", initial=[0.2, 0.6], rounds=2, per_round=1, tolerance=0.05),
                  window=dict(below=0.03, start=0.05, length=0.5), reference=False, observable="flowing_time")


def test_the_sequential_calibration_runs_its_rounds_and_resumes(tmp_path):
    cfg, preset = with_study(tmp_path, "calibration", SEQUENTIAL)
    counts = job_counts(snakemake(tmp_path, "-n", "calibrate", "--configfile", str(preset)).stdout)
    assert counts["simulate"] == 4 and counts["calibration_round"] == 1  # round 1 is known after round 0
    snakemake(tmp_path, "-j2", "calibrate", "--configfile", str(preset))
    root = tmp_path / "results" / "micro"
    r0 = yaml.safe_load((root / "calibration" / "round~0.yaml").read_text())
    r1 = yaml.safe_load((root / "calibration" / "round~1.yaml").read_text())
    # round 1 is the last of 2: done, the rounds spent (or, first, no new point left to propose)
    assert not r0["done"] and len(r0["points"]) == 1 and r1["done"]
    assert "2 rounds run" in r1["reason"] or "run already" in r1["reason"]
    # one seed where a case's runs scatter less than the seed tolerance, more where they do not
    # (a window of 27 exits: about 19 %)
    assert r0["seeds"]["60/0.045"] == 1 and r0["seeds"]["60/0.025"] == 3
    assert "30/0.045" not in r0["seeds"] and all(c["role"] == "fit" for c in r0["cases"] + r1["cases"])
    # the check: one run, at the estimate the design ended with, its measured flux in the fit's tables
    checks = list((root / "runs" / "angle~30").rglob("*.nc"))
    assert len(checks) == 1
    assert len(list((root / "runs").rglob("*.nc"))) == 4 + sum(r0["seeds"].values()) + 1
    obs = pd.read_csv(root / "tables" / "calibration_observations.csv")
    check = obs[obs.role == "check"]
    assert len(check) == 1 and check["friction.particle"].iloc[0] == pytest.approx(r1["estimate"])
    pts = pd.read_csv(root / "tables" / "calibration_points.csv")
    row = pts[(pts.angle == 30) & (pts.fit == "all")].iloc[0]
    assert row.role == "check" and not row.fitted
    if not check.censored.iloc[0]:
        assert row.prediction == pytest.approx(check.flux.iloc[0], rel=1e-9) and row.lo < row.prediction < row.hi
    small = [p for p in (root / "runs").rglob("*.nc") if "opening~0.025" in str(p)]
    with netCDF4.Dataset(small[0]) as nc:  # stopped once its window was out (or jammed before)
        assert nc.status in ("max_time", "jammed", "emptied")
    par = pd.read_csv(root / "tables" / "calibration.csv")
    assert par.parameter.tolist() == ["friction.particle"] and 0.1 <= par.estimate[0] <= 0.9
    text = (root / "calibrated.yaml").read_text()
    assert text.startswith("# Written by the workflow, never by hand")
    assert "Design: sequential" in text and "Estimate: friction.particle =" in text and "Code: hopper_sim" in text
    out = yaml.safe_load(text)
    assert out["scene"]["friction"]["particle"] == pytest.approx(par.estimate[0], rel=1e-3)
    # Resumable: nothing left to do; stopped after round 0's runs (round 1's fit and the final
    # fit never written), the same command runs round 1's fit and the final fit, no simulation.
    res = snakemake(tmp_path, "-n", "calibrate", "--configfile", str(preset))
    assert "Nothing to be done" in res.stdout + res.stderr
    for p in [root / "calibration" / "round~1.yaml", root / "calibrated.yaml", *(root / "tables").glob("calibration*")]:
        p.unlink()
    counts = job_counts(snakemake(tmp_path, "-n", "calibrate", "--configfile", str(preset)).stdout)
    assert "simulate" not in counts and counts["calibration_round"] == 1 and counts["calibration_fit"] == 1
    # config/calibrated.yaml is the rule's copy of the fit's preset
    snakemake(tmp_path, "-j1", "calibrated_config", "--configfile", str(preset))
    assert (tmp_path / "config" / "calibrated.yaml").read_text() == text
