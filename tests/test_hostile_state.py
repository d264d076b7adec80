"""Hostile state (issue 42): a checkpoint cannot lie or run code, the physically impossible is
refused by validate before anything runs, every long loop stops on SIGTERM, and no config,
however mangled, gets past validation other than as accepted or one line naming the key."""

import json
import math
import os
import pickle
import re
import shutil
import signal
import subprocess
import sys
import time
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from hopper_sim import campaign
from hopper_sim.cli import main
from hopper_sim.errors import ParameterError, RunStopped
from hopper_sim.io.netcdf import TIMING_ATTRS, TIMING_VARS, read_run
from hopper_sim.run_file import checkpoint_dir, simulate_to_file
from hopper_sim.scene import checkpoint, config, discharge
from hopper_sim.scene.discharge import Discharge, StopRequest

# Looked up, not imported: against code without it every test here fails on its own account.
CheckpointSetAside = getattr(discharge, "CheckpointSetAside", type("Missing", (UserWarning,), {}))

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "tests" / "data" / "tiny.yaml"
MICRO = ROOT / "tests" / "data" / "micro.yaml"
SCHEMA = ROOT / "workflow" / "schemas" / "config.schema.yaml"
SETS = ["time.max_time=1.0", "output.checkpoint_interval=null"]


def comparable(path):
    ds = read_run(path)
    for k in TIMING_ATTRS:
        ds.attrs.pop(k, None)
    return ds.drop_vars([v for v in TIMING_VARS if v in ds])


class StopAt(StopRequest):
    """A stop request that turns on at its ``at``-th look (placement rows, fill and discharge
    checks all look), as a signal arriving then would."""

    def __init__(self, at=None):
        self.at, self.looks = at, 0

    @property
    def signum(self):
        self.looks += 1
        return signal.SIGTERM if self.at is not None and self.looks >= self.at else None


@pytest.fixture(scope="module")
def cfg():
    return config.load(TINY, SETS)


@pytest.fixture(scope="module")
def reference(cfg, tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "run.nc"
    simulate_to_file(cfg, out, progress=False)
    return comparable(out)


@pytest.fixture(scope="module")
def stopped(cfg, tmp_path_factory):
    """The folder of a run stopped 0.15 s into the discharge (its 75th check): checkpoint and frames."""
    work = checkpoint_dir(tmp_path_factory.mktemp("stopped") / "run.nc")
    d = Discharge(cfg, progress=False, workdir=work, stop=StopAt())
    d.stop.at = d.stop.looks + 75
    with pytest.raises(RunStopped):
        d.run()
    d.rec.frames.close()
    assert len(d.rec.frame_time) >= 2 and d.rec.exit_time, "the checkpoint must hold frames and exits"
    return work


def copy_of(stopped, tmp_path):
    out = tmp_path / "run.nc"
    shutil.copytree(stopped, checkpoint_dir(out))
    return out


def resumes_afresh(cfg, out, reference, reason):
    """A resumed run that sets its checkpoint aside (named, with ``reason``) and starts afresh
    to the uninterrupted file; the folder set aside keeps what was there."""
    work = checkpoint_dir(out)
    before = sorted(p.relative_to(work) for p in work.rglob("*"))
    with pytest.warns(CheckpointSetAside, match=reason) as seen:
        rec = simulate_to_file(cfg, out, resume=True, progress=False)
    message, = [str(w.message) for w in seen if w.category is CheckpointSetAside]
    aside = Path(f"{work}.corrupt-1")
    assert str(aside) in message and "starts afresh" in message and "\n" not in message
    assert sorted(p.relative_to(aside) for p in aside.rglob("*")) == before
    assert rec.resumed == 0 and comparable(out).identical(reference)
    assert not work.exists()
    return aside


# 2. Checkpoints that cannot lie or attack ------------------------------------------------------
def test_a_checkpoint_is_plain_data_and_resumes_without_unpickling(cfg, stopped, reference, tmp_path,
                                                                   monkeypatch):
    out = copy_of(stopped, tmp_path)
    path = checkpoint_dir(out) / checkpoint.CHECKPOINT_FILE
    with np.load(path, allow_pickle=False) as z:  # every entry a plain array
        assert all(z[k].dtype != object for k in z.files)
        header = json.loads(z["header"].tobytes())
    assert header["$dict"]  # the state, as JSON
    for name in ("load", "loads", "Unpickler"):  # nothing on the read path may unpickle
        monkeypatch.setattr(pickle, name, lambda *a, **k: pytest.fail("unpickled"))
    rec = simulate_to_file(cfg, out, resume=True, progress=False)
    assert rec.resumed == 1 and comparable(out).identical(reference)


def test_a_checkpoint_of_renumbered_particles_resumes_across_more_renumberings(cfg, stopped, reference,
                                                                             tmp_path):
    """The particles are renumbered by place every neighbor.sort_every steps: the checkpoint
    holds a numbering of its own, and the resumed run renumbers again on the way to the
    uninterrupted file."""
    state = checkpoint.load(stopped, cfg)["engine"]
    ids, every = state["ids"], cfg["neighbor"]["sort_every"]
    assert every > 0 and state["_sorted_at"] > 0 and not np.array_equal(ids, np.arange(ids.size))
    assert state["step"] % every != 0  # stopped between two renumberings
    out = copy_of(stopped, tmp_path)
    rec = simulate_to_file(cfg, out, resume=True, progress=False)
    assert rec.resumed == 1 and rec.steps > state["_sorted_at"] + 2 * every
    assert comparable(out).identical(reference)


def test_the_record_travels_whole_whatever_fields_it_gains(cfg, tmp_path):
    """Every field of the run record goes through a checkpoint as it was: lists of numbers and
    of int arrays, tuples, dicts, numpy scalars, NaN and infinities."""
    d = Discharge(cfg, progress=False, workdir=tmp_path / "w")
    rec = d.rec
    rec.arch_sizes = [3, 4]  # as a new field recorded at jams would be
    rec.arch_members = [np.array([1, 2, 3], np.int64), np.array([], np.int64)]
    rec.phase_seconds = {"settle": 1.5, "odd": (np.float32(0.25), math.inf, -math.inf, math.nan)}
    rec.exit_particle = [np.int64(7), 8]
    d.save_checkpoint()
    back = checkpoint.load(tmp_path / "w", cfg)["record"]
    assert set(vars(back)) == set(vars(rec)) and back.frames is None
    assert back.arch_sizes == [3, 4] and [a.dtype for a in back.arch_members] == [np.int64] * 2
    assert [a.tolist() for a in back.arch_members] == [[1, 2, 3], []]
    odd = back.phase_seconds["odd"]
    assert type(odd) is tuple and type(odd[0]) is np.float32 and odd[1:3] == (math.inf, -math.inf)
    assert math.isnan(odd[3]) and type(back.exit_particle[0]) is np.int64
    assert back.monitor == rec.monitor and back.wall_names == rec.wall_names


def _flip_bit_in_an_array(path):
    """One bit of the positions flipped, the file rewritten as a valid npz: only the checksum
    can tell."""
    with np.load(path, allow_pickle=False) as z:
        entries = {k: z[k] for k in z.files}
    name = max((k for k in entries if k.startswith("a")), key=lambda k: entries[k].nbytes)
    raw = entries[name].view(np.uint8).reshape(-1).copy()
    raw[raw.size // 2] ^= 0x10
    entries[name] = raw.view(entries[name].dtype).reshape(entries[name].shape)
    with open(path, "wb") as fh:
        np.savez(fh, **entries)


def _random_bytes_in_the_file(path):
    data = bytearray(path.read_bytes())
    rng = np.random.default_rng(0)
    at = len(data) // 3
    data[at:at + 64] = rng.integers(0, 256, 64, dtype=np.uint8).tobytes()
    path.write_bytes(bytes(data))


def _truncated(path):
    path.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])


def _short_spool(path):
    spool = path.parent / "frames" / "pos.f32"
    data = spool.read_bytes()
    spool.write_bytes(data[: len(data) - 8])


def _lost_spool(path):
    shutil.rmtree(path.parent / "frames")


def _kilometre_coordinates(path):
    with open(path.parent / "frames" / "pos.f32", "r+b") as fh:
        fh.write(np.float32(1000.0).tobytes())


def _planted_npz_pickle(path):
    path.write_bytes(pickle.dumps(_Planted(path.parent / "planted-ran")))


class _Planted:
    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.mark.parametrize("damage, reason", [
    (_flip_bit_in_an_array, "does not match its sha256"),
    (_random_bytes_in_the_file, "unreadable|does not match"),
    (_truncated, "unreadable"),
    (_short_spool, "fewer than the .* frames"),
    (_lost_spool, "frames is missing"),
    (_kilometre_coordinates, "do not match the checkpoint's sha256"),
    (_planted_npz_pickle, "unreadable"),
])
def test_a_damaged_checkpoint_is_named_set_aside_and_the_run_starts_afresh(
        cfg, stopped, reference, tmp_path, damage, reason):
    out = copy_of(stopped, tmp_path)
    path = checkpoint_dir(out) / checkpoint.CHECKPOINT_FILE
    damage(path)
    resumes_afresh(cfg, out, reference, reason)
    assert not (tmp_path / "run.nc.checkpoint" / "planted-ran").exists()
    assert not list(tmp_path.rglob("planted-ran"))


def test_a_planted_pickle_of_the_old_format_never_runs(cfg, reference, tmp_path):
    out = tmp_path / "run.nc"
    work = checkpoint_dir(out)
    work.mkdir()
    marker = tmp_path / "planted-ran"
    (work / "checkpoint.pkl").write_bytes(pickle.dumps(_Planted(marker)))
    aside = resumes_afresh(cfg, out, reference, "is a pickle")
    assert not marker.exists() and (aside / "checkpoint.pkl").exists()


def test_the_workflow_simulate_job_sets_a_planted_pickle_aside_and_runs_afresh(cfg, reference, tmp_path):
    """The simulate rule's script, as Snakemake runs it, on a folder with a planted pickle."""
    import runpy
    from types import SimpleNamespace

    out = tmp_path / "run.nc"
    checkpoint_dir(out).mkdir()
    marker = tmp_path / "planted-ran"
    (checkpoint_dir(out) / "checkpoint.pkl").write_bytes(pickle.dumps(_Planted(marker)))
    scripts = ROOT / "workflow" / "scripts"
    job = SimpleNamespace(scriptdir=str(scripts), threads=1, params=SimpleNamespace(scene=cfg),
                          output=[str(out)], log=[str(tmp_path / "simulate.log")])
    with pytest.warns(CheckpointSetAside, match="is a pickle"):
        runpy.run_path(str(scripts / "simulate.py"), init_globals={"snakemake": job})
    assert not marker.exists() and (Path(f"{checkpoint_dir(out)}.corrupt-1") / "checkpoint.pkl").exists()
    assert comparable(out).identical(reference)
    assert "emptied: empty time" in (tmp_path / "simulate.log").read_text()


def test_each_checkpoint_set_aside_gets_its_own_name(cfg, stopped, tmp_path):
    out = copy_of(stopped, tmp_path)
    Path(f"{checkpoint_dir(out)}.corrupt-1").mkdir()
    _truncated(checkpoint_dir(out) / checkpoint.CHECKPOINT_FILE)
    with pytest.warns(CheckpointSetAside, match="corrupt-2"):
        d = Discharge(cfg, progress=False, workdir=checkpoint_dir(out), resume=True)
    assert d.set_aside == Path(f"{checkpoint_dir(out)}.corrupt-2") and d.rec.resumed == 0


def test_cli_resume_says_what_it_set_aside_and_starts_afresh(stopped, reference, tmp_path):
    out = copy_of(stopped, tmp_path)
    _flip_bit_in_an_array(checkpoint_dir(out) / checkpoint.CHECKPOINT_FILE)
    res = subprocess.run([sys.executable, "-m", "hopper_sim.cli", "run", str(TINY), "--out", str(out),
                          *[a for s in SETS for a in ("--set", s)], "--resume"],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    said = [x for x in res.stderr.splitlines() if "set aside" in x]
    assert len(said) == 1 and said[0].startswith("hopper-sim: warning: checkpoint ")
    assert f"{checkpoint_dir(out)}.corrupt-1" in said[0] and "sha256" in said[0]
    assert json.loads(res.stdout)["resumed"] == 0 and comparable(out).identical(reference)


def test_a_checkpoint_of_the_wrong_engine_shape_is_set_aside(cfg, stopped, tmp_path):
    """A checkpoint whose checksum holds but whose arrays do not fit the engine (written by
    someone else) is set aside before the engine is touched."""
    out = copy_of(stopped, tmp_path)
    work = checkpoint_dir(out)
    state = checkpoint.load(work, cfg)
    state["engine"]["pos"] = state["engine"]["pos"][:5]
    checkpoint.save(work, state)
    with pytest.warns(CheckpointSetAside, match="engine array pos"):
        d = Discharge(cfg, progress=False, workdir=work, resume=True)
    assert d.rec.resumed == 0 and d.eng.pos.shape == (cfg["particles"]["count"], 2)


# 4. SIGTERM in every long loop -------------------------------------------------------------------
def test_a_stop_during_the_placement_stops_it():
    cfg = config.load(TINY, SETS)
    with pytest.raises(RunStopped) as stop:
        Discharge(cfg, progress=False, stop=StopAt(1))
    assert stop.value.phase == "placement" and stop.value.checkpoint is None
    assert "while placing the fill" in str(stop.value)


def test_a_stop_during_the_fill_saves_it_and_the_resumed_run_is_identical(cfg, reference, tmp_path):
    from hopper_sim.scene.build import build

    out = tmp_path / "run.nc"
    rows = StopAt()
    build(cfg, stop=lambda: rows.signum)  # the placement looks once a row
    with pytest.raises(RunStopped) as stop:  # at the 20th check of the fill
        Discharge(cfg, progress=False, workdir=checkpoint_dir(out), stop=StopAt(rows.looks + 20))
    assert stop.value.phase == "fill" and "into the fill" in str(stop.value)
    assert stop.value.checkpoint == checkpoint_dir(out) / checkpoint.CHECKPOINT_FILE
    assert 0 < stop.value.t < 1.0
    rec = simulate_to_file(cfg, out, resume=True, progress=False)
    assert rec.resumed == 1 and comparable(out).identical(reference)


def test_sigterm_stops_a_fill_that_would_settle_for_ever(tmp_path):
    """A fill that never comes to rest (criterion 1e-300 J, 1000 s allowed) stops at SIGTERM
    within a check and saves its state."""
    out = tmp_path / "run.nc"
    proc = subprocess.Popen(
        [sys.executable, "-m", "hopper_sim.cli", "run", str(TINY), "--out", str(out),
         "--set", "fill.kinetic_energy=1e-300", "--set", "fill.max_time=1000"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGTERM, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 300
        frames = checkpoint_dir(out) / "frames"
        while proc.poll() is None and time.monotonic() < deadline and not frames.exists():
            time.sleep(0.05)
        time.sleep(2.0)  # well into the compilation or the fill
        assert proc.poll() is None
        proc.send_signal(signal.SIGTERM)
        sent = time.monotonic()
        _, err = proc.communicate(timeout=240)  # the first kernel call compiles, then one check
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "stopped by SIGTERM at" in err and "into the fill" in err and "--resume continues it" in err
    assert time.monotonic() - sent < 240
    assert (checkpoint_dir(out) / checkpoint.CHECKPOINT_FILE).exists()


# 4. Physical impossibilities, refused by validate ------------------------------------------------
def refused(*sets):
    with pytest.raises(ParameterError) as exc:
        config.load(TINY, list(sets))
    message = str(exc.value)
    assert "\n" not in message
    return message


def test_an_angle_too_shallow_for_the_fill_is_refused_with_its_range():
    message = refused("hopper.angle=0.5")
    assert message.startswith("hopper.angle = 0.5: the fill cannot be placed")
    smallest = float(re.search(r"allowed: 0 \(a flat bottom\) or ([\d.]+) to 80 deg", message).group(1))
    # the thesis' large bead, 0.77 cm, in 10 cm less three gaps: sin(angle) >= d / (w - 3 gap)
    assert smallest == pytest.approx(math.degrees(math.asin(0.0077 / (0.1 - 3 * 0.0005))), abs=1e-3)
    refused(f"hopper.angle={smallest - 0.01}")
    for ok in (0.0, smallest + 0.01):  # a flat bottom, and just above: placed, and quickly
        cfg = config.load(TINY, [f"hopper.angle={ok}"])
        from hopper_sim.scene.build import place, population

        rng = np.random.default_rng(0)
        pos, _ = place(cfg, population(cfg, rng), rng)
        assert np.isfinite(pos).all()
    # with a spread the largest particle is larger, and so is the angle
    assert float(re.search(r"or ([\d.]+) to 80", refused("hopper.angle=0.5", "particles.spread=0.2"))
                 .group(1)) > smallest + 1


def test_the_placement_itself_refuses_what_it_cannot_place_instead_of_looping():
    from hopper_sim.scene.build import place, population

    cfg = config.load(TINY)
    cfg["hopper"]["angle"] = 0.5  # past validate, as a caller that skips it would
    rng = np.random.default_rng(0)

    def too_long(*_):
        raise TimeoutError("the placement loops")
    previous = signal.signal(signal.SIGALRM, too_long)
    signal.alarm(20)
    try:
        with pytest.raises(ParameterError, match="hopper.angle = 0.5"):
            place(cfg, population(cfg, rng), rng)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def test_particles_wider_than_any_row_are_refused():
    message = refused("particles.diameters=[0.2, 0.2]")
    assert message.startswith("particles.diameters = [0.2, 0.2]: the fill cannot be placed")


@pytest.mark.parametrize("sets, key, side", [
    (["material.youngs=1e300"], "material.youngs", "up to"),
    (["material.youngs=1e-300"], "material.youngs", "down to"),
    (["particles.density=1e-300"], "particles.density", "down to"),
    (["particles.density=1e300"], "particles.density", "up to"),
    (["particles.density=null", "particles.total_mass=1e-300"], "particles.total_mass", "down to"),
    (["material.restitution.at_speed=1e-300"], "material.restitution.at_speed", "down to"),
    (["time.impact_speed=1e300"], "time.impact_speed", "up to"),
    # a step so short, or checks so far apart, that a stop signal would wait for ever
    (["material.youngs=1e30"], "material.youngs", "up to"),
    (["time.check_interval=100"], "time.check_interval", "up to"),
    (["time.dt=1e-12"], "time.dt", "down to"),
    (["time.max_time=1e300"], "time.max_time", "up to"),  # past the step counter
])
def test_a_material_whose_forces_or_time_step_cannot_be_represented_names_the_users_key(sets, key, side):
    message = refused(*sets)
    assert message.startswith(f"{key} = ") and "yield_force" not in message
    edge = float(re.search(rf"allowed: {re.escape(key)} {side} about ([-+.e\d]+)", message).group(1))
    inside, outside = (edge / 10, edge * 10) if side == "up to" else (edge * 10, edge / 10)
    config.load(TINY, sets[:-1] + [f"{key}={inside}"])  # the range it gives is the range
    refused(*sets[:-1], f"{key}={outside}")


def test_a_time_step_past_the_step_counter_is_refused():
    message = refused("time.safety=1e-300")
    assert message.startswith("time.safety = 1e-300") and "64-bit step counter" in message


def test_a_seed_the_run_file_cannot_store_is_refused_and_the_largest_it_can_is_taken(tmp_path):
    message = refused(f"seed={2**64}")
    assert message.startswith(f"seed = {2**64}") and str(2**64 - 1) in message
    cfg = config.load(TINY, [f"seed={2**64 - 1}"])
    import xarray as xr

    ds = xr.Dataset(attrs={"seed": cfg["seed"]})  # as netcdf.to_dataset writes it
    ds.to_netcdf(tmp_path / "seed.nc", engine="netcdf4")
    assert int(xr.open_dataset(tmp_path / "seed.nc", engine="netcdf4").attrs["seed"]) == 2**64 - 1


def test_collide_refuses_a_material_the_particles_pass_through(capsys):
    assert main(["collide", "--youngs", "1e-3", "--json"]) == 2
    out = capsys.readouterr()
    assert out.out == "" and len(out.err.splitlines()) == 1
    assert "pass through each other" in out.err and "youngs" in out.err
    assert main(["collide", "--shape", "disk", "--model", "elastic", "--youngs", "1e-3"]) == 2
    assert "line-contact law's range" in capsys.readouterr().err


@pytest.mark.parametrize("args, name", [
    (["--youngs", "1e300"], "youngs"), (["--model", "elastic", "--youngs", "1e300"], "youngs"),
    (["--density", "1e-300"], "density"), (["--density", "1e300"], "density"),
    (["--speed", "1e300"], "speed"), (["--speed", "1e-300"], "speed"),
    (["--diameter", "1e-300"], "diameter"),
])
def test_collide_refuses_numbers_its_closed_forms_cannot_represent(capsys, args, name):
    """One line naming the argument, never a traceback or an internal name (yield_force)."""
    assert main(["collide", *args]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith(f"hopper-sim collide: error: {name} = ")
    assert "yield_force" not in err


def test_collide_never_measures_a_collision_that_did_not_happen(monkeypatch):
    """Past the up-front check (lifted here), the particles that went through each other within
    a step are a SimulationError, not e = 1."""
    from hopper_sim import collide as lab
    from hopper_sim.contact.units import ContactModel
    from hopper_sim.errors import SimulationError

    monkeypatch.setattr(lab, "OVERLAP_LIMIT", math.inf)
    c = ContactModel(model="elastic", youngs=1e-3, damping=0.0, friction=0.0, wall_friction=0.0)
    with pytest.raises(SimulationError, match="passed through each other"):
        lab.collide(c, speed=0.5)


# 7. Fuzz: every mangled config is accepted or refused in one line --------------------------------
def _paths(node, path=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, path + (k,))
        if path:
            yield path
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, path + (i,))
        yield path
    else:
        yield path


def _replacement(rng, old):
    numeric = isinstance(old, (int, float)) and not isinstance(old, bool)
    if numeric and rng.random() < 0.6:  # the right type, the wrong size: past the schema's types
        scale = 10.0 ** int(rng.integers(-300, 301))
        if isinstance(old, int):
            return old * 10 ** int(rng.integers(0, 25)) + int(rng.integers(-2, 3))
        return (old or 1.0) * scale * (1 if rng.random() < 0.8 else -1)
    kinds = [math.nan, math.inf, -math.inf, -1, -1e-9, 0, 0.0, 1e300, -1e300, 1e-300, 2**64, 2**70,
             True, "1", "", None, [], [1.0], {}, {"x": 1}, 1.5, 7]
    if isinstance(old, (int, float)) and not isinstance(old, bool):
        kinds += [old * 1e6, old * 1e-6, -old, old + 0.5, int(old) if math.isfinite(old) else 0]
    return kinds[rng.integers(len(kinds))]


def mutations(base, rng, cases):
    """``cases`` copies of ``base`` with one to three values replaced (wrong types, NaN,
    infinities, negatives, huge, tiny), keys removed, or unknown keys added."""
    import copy

    paths = [p for p in _paths(base) if p]
    for _ in range(cases):
        cfg = copy.deepcopy(base)
        for _ in range(rng.integers(1, 4)):
            path = paths[rng.integers(len(paths))]
            node = cfg
            try:
                for k in path[:-1]:
                    node = node[k]
                old = node[path[-1]]
            except (KeyError, IndexError, TypeError):
                continue  # removed or replaced by an earlier mutation
            what = rng.integers(10)
            if what == 0 and isinstance(node, dict):
                del node[path[-1]]
            elif what == 1 and isinstance(node, dict):
                node[f"extra_{rng.integers(100)}"] = 1.0
            else:
                node[path[-1]] = _replacement(rng, old)
        yield cfg


def _accepted_or_refused(check, case) -> str:
    """"accepted" if ``check(case)`` passes, "refused" if it raises a one-line ParameterError;
    any other exception fails the test."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            check(case)
        return "accepted"
    except ParameterError as exc:
        assert str(exc) and "\n" not in str(exc), case
        return "refused"
    except Exception as exc:  # noqa: BLE001: the point of the test
        pytest.fail(f"{type(exc).__name__}: {exc} on {case!r}")


def test_fuzzed_scene_configs_are_accepted_or_refused_in_one_line():
    base = config.resolve(yaml.safe_load(TINY.read_text()))  # every key, at its value
    rng = np.random.default_rng(0)
    outcomes = {"accepted": 0, "refused": 0}
    started = time.monotonic()
    for case in mutations(base, rng, 500):
        outcomes[_accepted_or_refused(config.resolve, case)] += 1
    assert outcomes["refused"] > 300 and outcomes["accepted"] > 20, outcomes
    assert time.monotonic() - started < 120


def test_fuzzed_workflow_configs_are_accepted_or_refused_in_one_line():
    from snakemake.exceptions import WorkflowError
    from snakemake.utils import validate

    base = yaml.safe_load(MICRO.read_text())
    del base["verify"]  # the verification study's keys are the schema's alone
    small = {"container": {"width": 0.1, "height": 0.2}, "particles": {"count": 60}}
    base.update(  # one of each study, small
        jamming={"scene": small, "angles": [60], "openings_over_d": [3, 5], "seeds": 1},
        release_study={"angles": [60], "openings": [0.03], "seeds": 1,
                       "releases": [{"release": "tap"}, {"release": "kick", "kick_speed": 0.1}]},
        full_size={"cases": [{"angle": 60, "opening": 0.04}], "models": ["plastic"], "seeds": 1},
        calibration={"scene": small, "parameters": {"friction.particle": [0.2, 0.9]},
                     "design": {"points": 3, "seed": 0}, "seeds": 1, "angles": [60],
                     "openings": [0.035, 0.045], "reference": False, "bootstrap": 20})
    rng = np.random.default_rng(1)
    outcomes = {"accepted": 0, "schema": 0, "refused": 0}
    for case in mutations(base, rng, 200):
        try:
            validate(case, str(SCHEMA))
        except WorkflowError:
            outcomes["schema"] += 1  # the workflow's own schema refused it, as Snakemake says
            continue
        outcomes[_accepted_or_refused(lambda c: (campaign.check_all(c), campaign.run_files(c)), case)] += 1
    assert min(outcomes.values()) > 5, outcomes
