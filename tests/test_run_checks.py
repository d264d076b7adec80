"""Run files are refused, with one line naming them, unless they are complete, consistent records."""

import copy
import importlib.util
import re
import types
from pathlib import Path

import numpy as np
import pytest
import yaml

from hopper_sim.analysis.tables import flow_intervals, tables
from hopper_sim.errors import ParameterError
from hopper_sim.io.netcdf import read_run, scene_of, to_dataset, write_atomic
from hopper_sim.io.run_checks import RunFileError, check_run, check_scene_matches, default_remake, open_run
from hopper_sim.scene import config
from hopper_sim.scene.discharge import run_discharge

ROOT = Path(__file__).resolve().parents[1]
MICRO = ROOT / "tests" / "data" / "micro.yaml"


def _with_jam(ds):
    """The run with one synthetic jam at a third of its exits, released by one kick 0.2 s later
    (for a run that happened to have none)."""
    exits = ds.exit_time.values
    jam = float(exits[exits.size // 3])
    kick = jam + 0.15
    out = ds.drop_vars(["jam_time", "jam_detected", "restart_time", "kick_time", "kick_released",
                        "kick_speed", "kick_impulse", "kick_energy", "kick_energy_fraction"])
    out["jam_time"] = ("jam", [jam])
    out["jam_detected"] = ("jam", [kick])
    out["restart_time"] = ("restart", [0.0, kick])
    out["kick_time"] = ("kick", [kick])
    out["kick_released"] = ("kick", np.array([1], np.int8))
    out["kick_speed"] = ("kick", [0.05])
    out["kick_impulse"] = (("kick", "xy"), [[0.0, 0.0]])
    out["kick_energy"] = ("kick", [1e-4])
    out["kick_energy_fraction"] = ("kick", [0.01])
    out["n_jams"] = ((), 1)
    out["n_kicks"] = ((), 1)
    return out


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    """A real micro run (120 particles, 60 degrees; this seed jams once, is kicked free and
    empties), written once for the module; well under a second of simulation."""
    scene = yaml.safe_load(MICRO.read_text())["scene"]
    scene = {**scene, "hopper": {"angle": 60.0, "opening": 0.026}, "seed": 3}
    cfg = config.resolve(scene)
    ds = to_dataset(run_discharge(cfg, progress=False))
    if ds.sizes["jam"] == 0 or ds.sizes["restart"] < 2:
        ds = _with_jam(ds)
    path = tmp_path_factory.mktemp("runs") / "seed~3.nc"
    write_atomic(ds, path)
    return path, cfg


@pytest.fixture
def run(run_file):
    return read_run(run_file[0])


def _set(ds, **values):
    out = ds.copy(deep=True)
    for k, v in values.items():
        out[k] = out[k].copy(data=np.asarray(v, out[k].dtype))
    return out


def _refused(ds, what, path="results/quick/runs/seed~3.nc"):
    with pytest.raises(RunFileError) as err:
        check_run(ds, path)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"{path}: ")
    assert what in msg, msg
    return msg


def test_the_real_run_is_a_consistent_record(run_file, run):
    assert run.attrs["status"] == "emptied" and run.sizes["jam"] >= 1 and run.sizes["restart"] >= 2
    check_run(run, run_file[0])
    check_run(open_run(run_file[0]), run_file[0])
    check_scene_matches(run, run_file[1], run_file[0])
    assert (flow_intervals(run).duration >= 0).all()
    check_run(_with_jam(run), run_file[0])  # the fallback a jam-free run would get is consistent


def test_empty_time_before_the_last_jam_is_refused(run):
    jam = float(run.jam_time[-1])
    _refused(_set(run, empty_time=jam - 0.01), "is before the last jam at")


def test_empty_time_before_the_last_restart_is_refused(run):
    jam, restart = float(run.jam_time[-1]), float(run.restart_time[-1])
    assert restart > jam
    _refused(_set(run, empty_time=(jam + restart) / 2), "is before the last restart at")


def test_the_issue_case_empty_time_3_49_before_a_jam_at_34_s(run):
    """Issue 8: empty_time edited to 3.49 s in a run with a jam at 34 s gave a -30.5 s interval."""
    jams, detected = run.jam_time.values.copy(), run.jam_detected.values.copy()
    restarts, kicks = run.restart_time.values.copy(), run.kick_time.values.copy()
    jams[-1], detected[-1], restarts[-1], kicks[-1] = 34.0, 34.2, 34.2, 34.2
    ds = _set(run, jam_time=jams, jam_detected=detected, restart_time=restarts, kick_time=kicks,
              end_time=40.0, empty_time=3.49)
    _refused(ds, "empty_time 3.49 s is before the last jam at 34 s")
    with pytest.raises(RunFileError, match="negative"):
        flow_intervals(ds, "x.nc")  # the last guard, if the check were skipped


def test_non_monotone_exit_times_are_refused(run):
    ex = run.exit_time.values.copy()
    k = int(np.flatnonzero(np.diff(ex) > 0)[0])
    ex[k], ex[k + 1] = ex[k + 1], ex[k]
    _refused(_set(run, exit_time=ex), f"exit_time is not non-decreasing: exit {k + 1} at")


def test_exits_after_the_end_are_refused(run):
    _refused(_set(run, end_time=float(run.exit_time[-1]) - 0.01), "after the end of the run")


def test_discharged_count_off_by_one_is_refused(run):
    n = int(run.discharged_particles)
    _refused(_set(run, discharged_particles=n + 1), f"discharged_particles is {n + 1} but {n} exits")


def test_residual_that_loses_particles_is_refused(run):
    _refused(_set(run, residual_particles=int(run.residual_particles) + 1), "not the 120 particles")


def test_repeated_exit_particle_is_refused(run):
    who = run.exit_particle.values.copy()
    who[1] = who[0]
    _refused(_set(run, exit_particle=who), f"particle {who[0]} leaves 2 times")


def test_unknown_status_is_refused(run):
    ds = run.copy()
    ds.attrs["status"] = "finished"
    _refused(ds, "status 'finished' is not one of emptied, jammed, max_time")


def test_emptied_flag_inconsistent_with_status_is_refused(run):
    _refused(_set(run, emptied=0), "emptied is 0 but the status is 'emptied'")
    ds = _set(run, empty_time=np.nan)
    ds.attrs["status"] = "max_time"
    _refused(ds, "emptied is 1 but the status is 'max_time'")


def test_censored_run_with_an_empty_time_is_refused(run):
    ds = _set(run, emptied=0)
    ds.attrs["status"] = "max_time"
    _refused(ds, "has empty_time")


def test_jam_counts_and_order_are_checked(run):
    _refused(_set(run, n_jams=int(run.n_jams) + 1), "n_jams is")
    _refused(_set(run, n_kicks=int(run.n_kicks) + 1), "n_kicks is")
    restarts = run.restart_time.values.copy()
    restarts[-1] = float(run.jam_time[-1]) - 0.01
    _refused(_set(run, restart_time=restarts), "is before the jam 0 it follows")
    _refused(_set(run, jam_detected=run.jam_time.values - 0.01), "before it happened")


def test_missing_variable_and_attribute_are_refused(run):
    _refused(run.drop_vars("restart_time"), "missing variable restart_time")
    ds = run.copy()
    del ds.attrs["scene"]
    _refused(ds, "missing attribute scene")


def test_frame_times_must_not_go_back(run):
    t = run.time.values.copy()
    t[1] = t[0] - 0.01
    _refused(_set(run, time=t), "time is not non-decreasing: frame 1")


def _unreadable(path, what):
    with pytest.raises(RunFileError) as err:
        open_run(path)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: not a readable run file (") and what in msg, msg
    assert msg.endswith(f"; remake it with: {default_remake(path)}")


def test_truncated_file_is_named_with_the_command_that_remakes_it(run_file, tmp_path):
    data = run_file[0].read_bytes()
    bad = tmp_path / "truncated.nc"
    bad.write_bytes(data[: len(data) // 2])
    _unreadable(bad, "truncated or damaged")


def test_text_file_named_nc_is_refused(tmp_path):
    bad = tmp_path / "text.nc"
    bad.write_text("this is no netCDF file\n")
    _unreadable(bad, "not a netCDF file")


def test_missing_file_is_refused(tmp_path):
    _unreadable(tmp_path / "missing.nc", "no such file")


def test_remake_command_is_the_callers(tmp_path):
    with pytest.raises(RunFileError, match=r"; remake it with: snakemake -j2 --forcerun x$"):
        open_run(tmp_path / "missing.nc", remake="snakemake -j2 --forcerun x")


def test_scene_mismatch_names_the_key_and_both_values(run_file, run):
    path, cfg = run_file
    want = copy.deepcopy(cfg)
    want["friction"]["particle"] = 0.1
    with pytest.raises(RunFileError) as err:
        check_scene_matches(run, want, path)
    assert str(err.value) == (f"{path}: scene key friction.particle is 0.5 in the file but 0.1 in "
                              f"the config; remake it with: {default_remake(path)}")
    # numbers compare as floats, threads are ignored, a key on one side only differs
    want = copy.deepcopy(cfg)
    want["particles"]["count"] = float(want["particles"]["count"])
    want["threads"] = want["threads"] + 1
    check_scene_matches(run, want, path)
    want["output"]["new_key"] = 1
    with pytest.raises(RunFileError, match="scene key output.new_key is missing in the file but 1"):
        check_scene_matches(run, want, path)
    want = copy.deepcopy(cfg)
    del want["jam"]["window"]
    with pytest.raises(RunFileError, match="scene key jam.window is 0.15 in the file but missing"):
        check_scene_matches(run, want, path)
    assert scene_of(run)["friction"]["particle"] == 0.5


def test_tables_refuses_a_corrupted_file_and_reads_intact_ones(run_file, run, tmp_path):
    good = run_file[0]
    runs, intervals = tables([good])
    assert len(runs) == 1 and (intervals.duration >= 0).all()
    bad = tmp_path / "bad.nc"
    write_atomic(_set(run, empty_time=float(run.jam_time[-1]) - 0.01), bad)
    with pytest.raises(RunFileError, match=rf"^{re.escape(str(bad))}: empty_time .* is before the last jam"):
        tables([good, bad])
    truncated = tmp_path / "truncated.nc"
    truncated.write_bytes(good.read_bytes()[:1000])
    with pytest.raises(RunFileError, match=rf"^{re.escape(str(truncated))}: not a readable run file"):
        tables([good, truncated])


def _log_module():
    spec = importlib.util.spec_from_file_location("_log", ROOT / "workflow" / "scripts" / "_log.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("exc, one_line", [(RunFileError("x.nc: not a readable run file"), True),
                                           (ParameterError("hopper.opening = nan is out of range"), True),
                                           (ZeroDivisionError("boom"), False)])
def test_workflow_log_has_one_line_for_refused_inputs(tmp_path, monkeypatch, exc, one_line):
    import sys
    log = tmp_path / "job.log"
    monkeypatch.setattr(sys, "excepthook", sys.excepthook)  # restored after the test
    snakemake = types.SimpleNamespace(log=[str(log)])
    with pytest.raises(type(exc)):
        with _log_module().logged(snakemake):
            raise exc
    text = log.read_text()
    if one_line:
        assert text == f"error: {exc}\n"
    else:
        assert "Traceback" in text and "ZeroDivisionError: boom" in text
