"""A run is what its config says, on any thread count, interrupted or not; deep quasi-static
overlaps are the contact law's answer, not a blow-up."""

import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hopper_sim import materials as mat
from hopper_sim.engine.simulation import ContactModel, Engine, SimulationError, Walls
from hopper_sim.io.netcdf import TIMING_ATTRS, TIMING_VARS, read_run
from hopper_sim.run_file import checkpoint_dir, simulate_to_file
from hopper_sim.scene.checkpoint import CHECKPOINT_FILE
from hopper_sim.scene import config

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "tests" / "data" / "tiny.yaml"
# A tiny hopper that jams and is kicked: the checkpoint must carry the kick RNG and the monitor.
SETS = ["hopper.opening=0.02", "particles.count=200", "jam.window=0.1", "jam.max_failed_kicks=4",
        "time.max_time=3.0"]


def comparable(path):
    """A run file without what says when and how fast it ran."""
    ds = read_run(path)
    for k in TIMING_ATTRS:
        ds.attrs.pop(k, None)
    return ds.drop_vars([v for v in TIMING_VARS if v in ds])


def hopper_sim(*args, env=None, **kw):
    cmd = [sys.executable, "-m", "hopper_sim.cli", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600, **kw)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "run.nc"
    rec = simulate_to_file(config.load(TINY, SETS), out, progress=False)
    assert rec.kick_time, "the reference must exercise kicks"
    return out


def test_one_two_and_four_threads_give_identical_files(reference, tmp_path):
    env = dict(os.environ, NUMBA_NUM_THREADS="4")  # more threads than this machine's cores
    for threads in (1, 2, 4):
        out = tmp_path / f"t{threads}.nc"
        res = hopper_sim("run", TINY, "--out", out, "--threads", threads,
                         *[a for s in SETS for a in ("--set", s)], env=env)
        assert res.returncode == 0, res.stderr
        assert read_run(out).attrs["threads"] == threads
        assert comparable(out).identical(comparable(reference)), threads


def test_the_skin_changes_how_often_lists_are_rebuilt_never_the_result(reference, tmp_path):
    # Every contact is in the list whatever the skin and its horizon, and particles that leave
    # are parked, so the rebuild schedule must not show in the result.
    rebuilds = {}
    for skin, horizon in ((0.05, 0), (0.6, 0), (0.05, 200)):
        out = tmp_path / f"skin{skin}_{horizon}.nc"
        cfg = config.load(TINY, SETS + [f"neighbor.skin={skin}", f"neighbor.horizon={horizon}"])
        rec = simulate_to_file(cfg, out, progress=False)
        rebuilds[skin, horizon] = rec.rebuilds["discharge"]
        assert rec.rebuilds["discharge"] > 0
        assert comparable(out).identical(comparable(reference)), (skin, horizon)
    assert rebuilds[0.05, 200] < rebuilds[0.05, 0]


def test_a_killed_run_resumes_to_the_identical_file(reference, tmp_path):
    out = tmp_path / "run.nc"
    args = ["run", TINY, "--out", out, *[a for s in SETS for a in ("--set", s)],
            "--set", "output.checkpoint_interval=0.05"]
    proc = subprocess.Popen([sys.executable, "-m", "hopper_sim.cli", *map(str, args)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ckpt = checkpoint_dir(out) / CHECKPOINT_FILE
    deadline = time.monotonic() + 300
    while proc.poll() is None and time.monotonic() < deadline and not ckpt.exists():
        time.sleep(0.02)
    time.sleep(0.3)  # a few checkpoints into the discharge (it lasts over a second here)
    assert proc.poll() is None, "the run ended before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not out.exists() and ckpt.exists()
    res = hopper_sim(*args, "--resume")
    assert res.returncode == 0, res.stderr
    back = read_run(out)
    assert back.attrs["resumed"] == 1
    assert comparable(out).identical(comparable(reference))
    assert not checkpoint_dir(out).exists()
    assert (out.stat().st_mode & 0o777) == 0o666 & ~_umask()


def test_sigterm_saves_a_checkpoint_and_the_resumed_run_is_identical(reference, tmp_path):
    """A run told to stop (SIGTERM: a kill or a cluster's time limit) saves its state at the next
    check and exits 143, naming the signal and --resume; resuming gives the uninterrupted file.
    The signal comes as soon as the run has made its folder, while it compiles or fills: it takes
    effect at the first check. Periodic checkpoints are off: the resumed run starts from the one
    the signal saved."""
    out = tmp_path / "run.nc"
    args = ["run", TINY, "--out", out, *[a for s in SETS for a in ("--set", s)]]
    proc = subprocess.Popen([sys.executable, "-m", "hopper_sim.cli", *map(str, args),
                             "--set", "output.checkpoint_interval=null"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGTERM, signal.SIG_DFL))
    frames = checkpoint_dir(out) / "frames"
    deadline = time.monotonic() + 300
    while proc.poll() is None and time.monotonic() < deadline and not frames.exists():
        time.sleep(0.01)
    assert proc.poll() is None, "the run ended before it could be stopped"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "stopped by SIGTERM" in err and "--resume continues it" in err
    assert not out.exists() and (checkpoint_dir(out) / CHECKPOINT_FILE).exists()
    res = hopper_sim(*args, "--resume")
    assert res.returncode == 0, res.stderr
    assert read_run(out).attrs["resumed"] == 1
    assert comparable(out).identical(comparable(reference))


def test_stop_on_signals_asks_once_a_second_ctrl_c_stops_at_once_and_handlers_come_back():
    """Whatever this process inherited (a background job starts with SIGINT ignored), with
    Python's own Ctrl-C handler the first SIGINT asks, the second stops; an ignored SIGINT stays
    ignored; the handlers come back."""
    from hopper_sim.scene.discharge import stop_on_signals

    inherited = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with stop_on_signals():
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        signal.signal(signal.SIGINT, signal.default_int_handler)
        _ask_then_stop_at_once()
    finally:
        signal.signal(signal.SIGINT, inherited)


def _ask_then_stop_at_once():
    from hopper_sim.scene.discharge import stop_on_signals

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt):
        with stop_on_signals() as request:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)  # Python runs the handler at its next instruction
            assert request.signum == signal.SIGINT
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)
            pytest.fail("a second Ctrl-C must stop at once")
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_a_stop_signal_inside_the_loop_stops_it_at_the_next_check(reference, tmp_path, monkeypatch):
    """The signal arrives at a known check (the fifth): RunStopped carries it and the time, the
    saved state resumes to the uninterrupted file, and the handlers are put back."""
    from hopper_sim.errors import RunStopped
    from hopper_sim.scene import discharge

    class SignalAtFifthCheck(discharge.DischargeRules):
        calls = 0

        def after_check(self, t, *args):
            SignalAtFifthCheck.calls += 1
            if SignalAtFifthCheck.calls == 5:
                os.kill(os.getpid(), signal.SIGTERM)
                self.signalled_at = t
            return super().after_check(t, *args)

    monkeypatch.setattr(discharge, "DischargeRules", SignalAtFifthCheck)
    inherited = signal.signal(signal.SIGTERM, signal.SIG_DFL)  # whatever this process was given
    cfg = config.load(TINY, SETS + ["output.checkpoint_interval=null"])
    out = tmp_path / "run.nc"
    with pytest.raises(RunStopped) as stop:
        simulate_to_file(cfg, out, progress=False)
    assert stop.value.signum == signal.SIGTERM and "SIGTERM" in str(stop.value)
    assert SignalAtFifthCheck.calls == 5  # it stopped before the next check
    assert stop.value.t == pytest.approx(5 * cfg["time"]["check_interval"], rel=0.05)
    assert stop.value.checkpoint == checkpoint_dir(out) / CHECKPOINT_FILE and stop.value.checkpoint.exists()
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    signal.signal(signal.SIGTERM, inherited)
    monkeypatch.undo()
    simulate_to_file(cfg, out, resume=True, progress=False)
    assert comparable(out).identical(comparable(reference))


def test_without_a_bar_each_checkpoint_logs_one_line(reference, tmp_path, capfd):
    """A run with no progress bar (a pipe, a cluster job) says where it is at each checkpoint,
    on stderr, and the result is the same."""
    out = tmp_path / "run.nc"
    simulate_to_file(config.load(TINY, SETS + ["output.checkpoint_interval=0.1"]), out, progress=False)
    pattern = re.compile(r"checkpoint: t = [\d.]+ s after the plate's removal, (\d+) of 200 particles out "
                         r"\([\d.]+ g\), \d+ jams, \d+ s wall$")
    found = [pattern.match(x) for x in capfd.readouterr().err.splitlines() if x.startswith("checkpoint:")]
    assert found and all(found)
    out_so_far = [int(m.group(1)) for m in found]
    assert out_so_far == sorted(out_so_far) and out_so_far[-1] > 0
    assert comparable(out).identical(comparable(reference))


def test_checkpoints_and_run_files_record_the_code_that_ran_not_the_files_on_disk(tmp_path, monkeypatch):
    """Code edited (or pulled) while a run goes on must not relabel it: the fingerprint a
    checkpoint and a run file record is the one hashed when the run's code was loaded, whatever
    the files on disk hash to when they are written, and so is the commit a run file names."""
    from hopper_sim import fingerprint
    from hopper_sim.io import netcdf
    from hopper_sim.io.netcdf import to_dataset
    from hopper_sim.scene import checkpoint
    from hopper_sim.scene.discharge import Discharge

    for module in (fingerprint, checkpoint, netcdf):  # wherever a hash of the files could be taken
        monkeypatch.setattr(module, "code_fingerprint", lambda *parts: "edited-on-disk", raising=False)
    cfg = config.load(TINY, SETS)
    work = checkpoint_dir(tmp_path / "run.nc")
    d = Discharge(cfg, progress=False, workdir=work)
    d.save_checkpoint()
    assert checkpoint.load(work, cfg)["physics_code"] == fingerprint.LOADED_PHYSICS_CODE != "edited-on-disk"
    # and a commit or pull meanwhile: git would now name another commit
    import subprocess
    monkeypatch.setattr(netcdf.subprocess, "run", lambda *a, **k: subprocess.CompletedProcess(
        a, 0, stdout="0123456789abcdef0123456789abcdef01234567\n", stderr=""))
    rec = Discharge(cfg, progress=False, workdir=work, resume=True).run()
    attrs = to_dataset(rec, frames=False).attrs
    assert attrs["physics_code"] == fingerprint.LOADED_PHYSICS_CODE
    assert attrs["git_commit"] == netcdf.LOADED_COMMIT and not attrs["git_commit"].startswith("0123456789")


def _umask():
    m = os.umask(0)
    os.umask(m)
    return m


def test_resume_refuses_a_checkpoint_of_another_scene(tmp_path):
    from hopper_sim.scene.checkpoint import StaleCheckpoint
    from hopper_sim.scene.discharge import Discharge

    cfg = config.load(TINY, SETS + ["output.checkpoint_interval=1e-9"])
    work = checkpoint_dir(tmp_path / "run.nc")
    d = Discharge(cfg, progress=False, workdir=work)
    d.save_checkpoint()
    other = config.load(TINY, SETS + ["output.checkpoint_interval=1e-9", "friction.particle=0.3"])
    with pytest.raises(StaleCheckpoint, match="friction.particle"):
        Discharge(other, progress=False, workdir=work, resume=True)
    # another thread count is the same scene: it resumes
    same = config.load(TINY, SETS + ["output.checkpoint_interval=1e-9", "threads=2"])
    assert Discharge(same, progress=False, workdir=work, resume=True).rec.resumed == 1


# Deep overlap under a slowly growing load ------------------------------------------------
R, F_Y = 0.00301, 0.0152  # the thesis' small bead and yield force


def loaded_sphere(load, ramp_s=0.05, hold_s=0.02, **engine_kw):
    """A plastic sphere on a rigid floor pressed by a load that grows over ramp_s (as a bead at
    the foot of an incline is loaded by the bed settling on it), damped by a background drag."""
    c = ContactModel(model="plastic", yield_force=F_Y, friction=0.0, wall_friction=0.0)
    walls = Walls()
    walls.add("floor", (-0.05, 0.0), (0.05, 0.0), False, False)
    eng = Engine([[0.0, R]], [R], c, walls=walls, gravity=(0.0, 0.0), **engine_kw)
    eng.set_drag(3000.0)
    g = load / eng.mass[0]
    ramp = 100
    for k in range(ramp):
        eng.set_gravity((0.0, -g * (k + 1) / ramp))
        eng.run(max(1, int(ramp_s / ramp / eng.dt)))
    eng.run(int(hold_s / eng.dt))
    return eng


def thornton_ning_static_overlap(load):
    """Overlap of a sphere on a rigid flat under a load past yield, on the plastic branch."""
    kn = 4.0 / 3.0 * mat.effective_modulus(4.8e6, 0.5, math.inf, 0.0) * math.sqrt(R)
    alpha_y = (F_Y / kn) ** (2.0 / 3.0)
    return alpha_y + (load - F_Y) / (1.5 * F_Y / alpha_y)


def test_slow_plastic_flattening_past_the_check_depth_is_recorded_not_an_abort():
    load = 2.5  # N: the plastic branch sinks to ~0.37 of the radius, past overlap.check = 0.3
    eng = loaded_sphere(load)
    alpha = R - eng.pos[0, 1]
    assert alpha / R > eng.overlap_check
    assert alpha == pytest.approx(thornton_ning_static_overlap(load), rel=0.02)
    assert eng.max_overlap_seen >= alpha / R and eng.deep_contacts == 1
    assert eng.max_overlap_particle == 0


def test_an_overlap_past_the_geometric_limit_stops_the_run():
    with pytest.raises(SimulationError, match="pass through"):
        loaded_sphere(8.0)  # ~1.2 radii on the plastic branch


def test_a_violent_impact_past_the_check_depth_is_a_runaway():
    c = ContactModel(model="elastic", damping=0.0, friction=0.0, wall_friction=0.0)
    walls = Walls()
    walls.add("floor", (-0.05, 0.0), (0.05, 0.0), False, False)
    eng = Engine([[0.0, R * 1.01]], [R], c, walls=walls, vel=[[0.0, -40.0]], gravity=(0.0, 0.0))
    with pytest.raises(SimulationError, match="runaway overlap"):
        eng.run(2000)
