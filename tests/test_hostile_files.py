"""Hostile input, files: run files that lie, outputs that would replace inputs, two writers of one
output, hints that would start the wrong campaign, a full disk, a closed pipe, absurd movie sizes.

Each case is refused with one line naming the file (or option), the value and what is allowed,
before any long computation; nothing a command was given is destroyed. The run files are edits
of test_run_checks' micro run (no new simulation).
"""

import errno
import fcntl
import os
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import hopper_sim
from hopper_sim.cli import main
from hopper_sim.errors import ParameterError
from hopper_sim.io.netcdf import read_run, write_atomic
from hopper_sim.io.run_checks import RunFileError, check_run, default_remake, open_run

from test_run_checks import _set, run_file  # noqa: F401 (the module's micro run, a fixture)

ROOT = Path(__file__).resolve().parents[1]
SRC = Path(hopper_sim.__file__).resolve().parents[1]  # the code under test


@pytest.fixture
def run(run_file):  # noqa: F811
    return read_run(run_file[0])


def _write(tmp_path, name, ds):
    path = tmp_path / name
    write_atomic(ds, path)
    return str(path)


def _with_scene(ds, **edits):
    """The run with keys of its embedded scene changed (dotted keys: hopper.opening=...)."""
    out = ds.copy()
    scene = yaml.safe_load(ds.attrs["scene"])
    for key, value in edits.items():
        node = scene
        *heads, tail = key.split(".")
        for head in heads:
            node = node[head]
        node[tail] = value
    out.attrs["scene"] = yaml.safe_dump(scene, sort_keys=True)
    return out


def _one_line_error(capsys, argv, *words):
    """main(argv) refuses with exit code 2, one line on stderr holding ``words``, nothing on stdout."""
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith("hopper-sim "), err
    for word in words:
        assert word in err, err
    return err


# --- 1. One reader: consistent records, each run once ---------------------------------------

def test_beverloo_refuses_the_same_file_given_twice(run, tmp_path, capsys):
    a = _write(tmp_path, "a.nc", run)
    b = _write(tmp_path, "b.nc", _with_scene(run, **{"hopper.opening": 0.032}))
    _one_line_error(capsys, ["beverloo", a, b, b], f"{b}: the same file as {b}, given twice")


def test_beverloo_refuses_a_copy_of_a_run_as_a_second_seed(run, tmp_path, capsys):
    a = _write(tmp_path, "a.nc", run)
    b = _write(tmp_path, "b.nc", _with_scene(run, **{"hopper.opening": 0.032}))
    copy = str(tmp_path / "b_copy.nc")
    shutil.copy(b, copy)
    _one_line_error(capsys, ["beverloo", a, b, copy], f"{copy}: the same run as {b}")
    _one_line_error(capsys, ["flux-ratio", "--full", a, "--small", a], "given twice")


def _swapped(times):
    """The times with the first two different ones swapped: two exits out of order."""
    k = int(np.flatnonzero(np.diff(times) > 0)[0])
    out = times.copy()
    out[k], out[k + 1] = times[k + 1], times[k]
    return out


@pytest.mark.parametrize("edit, words", [
    (lambda ds: _set(ds, empty_time=-5.0), "empty_time -5 s is outside the run"),
    (lambda ds: _set(ds, radius=np.where(np.arange(ds.sizes["atom"]) == 7, -ds.radius.values,
                                         ds.radius.values)), "radius[7] is -"),
    (lambda ds: _set(ds, exit_time=_swapped(ds.exit_time.values)), "exit_time is not non-decreasing"),
], ids=["negative empty time", "negative radius", "exits out of order"])
@pytest.mark.parametrize("command", ["flux-parts", "beverloo"])
def test_flux_parts_and_beverloo_check_the_run_file(run, tmp_path, capsys, edit, words, command):
    bad = _write(tmp_path, "bad.nc", edit(run))
    _one_line_error(capsys, [command, bad], f"{bad}: ", words, "remake it with:")


@pytest.mark.parametrize("command", ["flux-parts", "beverloo"])
def test_a_jammed_status_with_emptied_1_is_refused(run, tmp_path, capsys, command):
    ds = run.copy()
    ds.attrs["status"] = "jammed"
    bad = _write(tmp_path, "bad.nc", ds)
    _one_line_error(capsys, [command, bad], f"{bad}: emptied is 1 but the status is 'jammed'")


def test_an_unparsable_scene_is_one_line_not_a_yaml_traceback(run, tmp_path, capsys):
    ds = run.copy()
    ds.attrs["scene"] = "hopper: {angle: [60"
    bad = _write(tmp_path, "bad.nc", ds)
    _one_line_error(capsys, ["beverloo", bad, bad], f"{bad}: the scene attribute is not a YAML mapping")


def test_an_embedded_scene_without_a_key_its_readers_use_is_refused_by_name(run):
    ds = run.copy()
    scene = yaml.safe_load(ds.attrs["scene"])
    del scene["empty"]["exit_margin"]
    ds.attrs["scene"] = yaml.safe_dump(scene)
    with pytest.raises(RunFileError, match=r"the embedded scene has no empty\.exit_margin"):
        check_run(ds, "x.nc")
    with pytest.raises(RunFileError, match=r"hopper\.angle = 'steep', expected a finite number >= 0"):
        check_run(_with_scene(run, **{"hopper.angle": "steep"}), "x.nc")
    with pytest.raises(RunFileError, match=r"empty\.exit_margin = -0\.02, expected a finite number >= 0"):
        check_run(_with_scene(run, **{"empty.exit_margin": -0.02}), "x.nc")


def _flowing(run):
    """The run without its jams and kicks: nothing the empty time must come after, no exit
    shaken loose by a kick."""
    return _set(run.isel(jam=slice(0, 0), kick=slice(0, 0), restart=slice(0, 1)), n_jams=0, n_kicks=0)


def test_an_empty_time_cut_to_a_tenth_is_refused_sloped(run, tmp_path):
    """theta > 0: the empty time is when the top particle falls below the outlet; every later
    exit is a fall through exit_margin. Cut to a tenth, most exits lie long after it."""
    assert yaml.safe_load(run.attrs["scene"])["hopper"]["angle"] > 0
    flowing = _flowing(run)
    check_run(flowing, "flowing.nc")
    cut = _set(flowing, empty_time=float(run.empty_time) / 10)
    with pytest.raises(RunFileError, match=r"is too early for its exits: \d+ of \d+ come after it"):
        check_run(cut, "cut.nc")
    from hopper_sim.analysis.tables import tables

    bad = _write(tmp_path, "cut.nc", cut)
    with pytest.raises(RunFileError, match="too early for its exits"):
        tables([bad])  # the workflow's tables, and so its Beverloo slope, never see it


def test_the_sloped_bound_comes_from_the_scenes_exit_margin(run):
    """Exits 0.2 s after the empty time: too late for a fall through 2 cm, not through 20 cm."""
    last = float(run.exit_time[-1])
    assert last - 0.2 > max(float(run.restart_time[-1]), float(run.jam_time[-1]))
    early = _set(run, empty_time=last - 0.2)
    with pytest.raises(RunFileError, match=r"empty\.exit_margin = 0\.02 m"):
        check_run(early, "x.nc")
    check_run(_with_scene(early, **{"empty.exit_margin": 0.2}), "x.nc")


def _flat(run, empty):
    """The run as a flat-bottomed one (theta = 0) that emptied at ``empty``."""
    return _set(_with_scene(_flowing(run), **{"hopper.angle": 0.0}), empty_time=empty)


def test_a_flat_runs_empty_time_is_its_last_exit_before_a_quiet_stretch(run):
    """theta = 0: the empty time is an exit, and at most empty.flat_trickle flow exits follow."""
    ex = run.exit_time.values
    trickle = yaml.safe_load(run.attrs["scene"])["empty"]["flat_trickle"]
    after = {float(t): int((ex > t).sum()) for t in np.unique(ex)}
    allowed = min(t for t, n in after.items() if n <= trickle)
    too_early = max(t for t, n in after.items() if n > trickle)
    assert 0 < after[allowed] <= trickle
    check_run(_flat(run, float(ex[-1])), "x.nc")
    check_run(_flat(run, allowed), "x.nc")  # the trickle after it is allowed
    with pytest.raises(RunFileError, match=r"flow exits come after it, more than empty\.flat_trickle = 2"):
        check_run(_flat(run, too_early), "x.nc")
    with pytest.raises(RunFileError, match="is none of the exit times"):
        check_run(_flat(run, float(ex[-1]) - 1e-4), "x.nc")
    with pytest.raises(RunFileError, match="flow exits come after it"):
        check_run(_flat(run, float(ex[ex.size // 10])), "x.nc")  # cut to a tenth of the discharge


def test_an_older_file_without_exit_mass_is_read(run, tmp_path, capsys):
    good = _write(tmp_path, "new.nc", run)
    old = _write(tmp_path, "old.nc", run.drop_vars(["exit_mass", "exit_radius", "mass_discharged"]))
    assert main(["flux-parts", good, "--json"]) == 0
    want = capsys.readouterr().out
    assert main(["flux-parts", old, "--json"]) == 0
    assert capsys.readouterr().out == want.replace(good, old)


def test_an_older_file_without_what_cannot_be_derived_is_refused_by_name(run, tmp_path, capsys):
    old = _write(tmp_path, "old.nc", run.drop_vars(["fill_time"]))
    _one_line_error(capsys, ["beverloo", old, old], f"{old}: a run file of an older format, without fill_time",
                    "remake it with: hopper-sim run")


# --- 3. Outputs that never destroy inputs ---------------------------------------------------

@pytest.fixture
def no_simulation(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a simulation was started")
    monkeypatch.setattr("hopper_sim.run_file.simulate_to_file", refuse)


def test_run_refuses_its_scene_as_out(tmp_path, capsys, no_simulation):
    scene = tmp_path / "s.yaml"
    scene.write_text("particles: {count: 60}\n")
    _one_line_error(capsys, ["run", str(scene), "--out", str(scene)],
                    f"--out = '{scene}' is the input {scene} of the same command")
    link = tmp_path / "link.yaml"
    link.symlink_to(scene)
    _one_line_error(capsys, ["run", str(scene), "--out", str(link)], "is the input")
    assert scene.read_text() == "particles: {count: 60}\n"


def test_movie_refuses_its_run_file_as_out(run_file, tmp_path, capsys):  # noqa: F811
    path = tmp_path / "r.nc"
    shutil.copy(run_file[0], path)
    before = path.read_bytes()
    _one_line_error(capsys, ["movie", str(path), "--out", str(path)], "is the input")
    assert path.read_bytes() == before


def _hold_lock_in_a_child(out):
    """A child process that holds OUT.lock (fcntl, its PID inside) until killed."""
    code = textwrap.dedent(f"""
        import fcntl, os, sys, time
        fd = os.open({str(out) + '.lock'!r}, os.O_RDWR | os.O_CREAT)
        fcntl.flock(fd, fcntl.LOCK_EX)
        os.write(fd, str(os.getpid()).encode())
        print("locked", flush=True)
        time.sleep(60)
    """)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "locked"
    return child


def test_a_second_writer_of_one_output_is_refused_at_once_with_the_others_pid(run_file, tmp_path):  # noqa: F811
    from hopper_sim.run_file import checkpoint_dir, simulate_to_file

    out = tmp_path / "run.nc"
    work = checkpoint_dir(out)
    work.mkdir()
    (work / "checkpoint.pkl").write_bytes(b"the first run's state")
    child = _hold_lock_in_a_child(out)
    try:
        start = time.perf_counter()
        with pytest.raises(ParameterError) as err:
            simulate_to_file(run_file[1], out, progress=False)
        assert time.perf_counter() - start < 5  # at once, not after a simulation
        msg = str(err.value)
        assert f"PID {child.pid}" in msg and "is being written by another run" in msg and "\n" not in msg
        assert (work / "checkpoint.pkl").read_bytes() == b"the first run's state"
    finally:
        child.kill()
        child.wait()
    # The child died without releasing anything: its lock died with it, and its file is taken over.
    from hopper_sim.outputs import hold

    assert Path(f"{out}.lock").exists()
    with hold(out) as lock:
        assert lock.read_text().strip() == str(os.getpid())
    assert not Path(f"{out}.lock").exists()


def test_the_lock_is_held_while_a_run_writes_and_released_after(run_file, tmp_path, monkeypatch):  # noqa: F811
    import hopper_sim.run_file as rf

    out = tmp_path / "run.nc"
    seen = {}

    def fake_run(cfg, progress, workdir, resume):
        fd = os.open(f"{out}.lock", os.O_RDWR)
        with pytest.raises(BlockingIOError):
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.close(fd)
        seen["locked"] = True
        raise RuntimeError("stop here")

    monkeypatch.setattr(rf, "run_discharge", fake_run)
    with pytest.raises(RuntimeError, match="stop here"):
        rf.simulate_to_file(run_file[1], out)
    assert seen["locked"] and not Path(f"{out}.lock").exists()


# --- 5. Hints that work ---------------------------------------------------------------------

@pytest.mark.parametrize("preset, configfile", [("thesis", "config/thesis.yaml"), ("quick", "config/config.yaml")])
def test_a_remake_hint_names_the_presets_configfile_and_the_exact_target(tmp_path, monkeypatch, preset, configfile):
    monkeypatch.chdir(ROOT)  # where snakemake runs
    path = tmp_path / "results" / preset / "runs" / "angle~60" / "scene~abc.nc"
    with pytest.raises(RunFileError) as err:
        open_run(path)
    msg = str(err.value)
    target = f"results/{preset}/runs/angle~60/scene~abc.nc"
    assert msg.endswith(f"remake it with: rm {path} && snakemake -j2 --configfile {configfile} {target}"), msg


def test_a_remake_hint_in_the_workflow_names_the_config_files_it_was_given(monkeypatch):
    from hopper_sim.io.run_checks import WORKFLOW_CONFIG_ENV

    monkeypatch.setenv(WORKFLOW_CONFIG_ENV, '{"preset": "mine", "configfiles": ["/data/mine.yaml"]}')
    assert default_remake("results/mine/tables/runs.csv") == \
        "rm results/mine/tables/runs.csv && snakemake -j2 --configfile /data/mine.yaml results/mine/tables/runs.csv"
    assert "--configfile CONFIG.yaml (the config file with preset.name other)" in default_remake("results/other/x.nc")


@pytest.mark.parametrize("preset, configfile", [("thesis", "config/thesis.yaml"), ("quick", "config/config.yaml")])
def test_the_reports_study_commands_name_the_presets_configfile(monkeypatch, preset, configfile):
    """A thesis report's ``snakemake -j2 jamming`` would run the quick preset's study."""
    from hopper_sim import report

    monkeypatch.chdir(ROOT)
    for target in ("jamming", "release_study", "verify"):
        assert report._make({"preset": {"name": preset}}, target) == \
            f"snakemake -j2 --configfile {configfile} {target}"


def test_no_hint_in_src_or_workflow_omits_the_configfile():
    """A bare ``snakemake -j2`` remake (rm ... && snakemake -j2) starts the default campaign."""
    for folder in (SRC / "hopper_sim", ROOT / "workflow"):
        for path in folder.rglob("*"):
            if path.suffix in (".py", ".smk"):
                text = path.read_text()
                assert "&& snakemake -j2\"" not in text and "&& snakemake -j2'" not in text, path
                for target in ("jamming", "release_study"):  # the report's study commands
                    assert f"`snakemake -j2 {target}`" not in text, (path, target)


# --- 6. Resource faults ---------------------------------------------------------------------

def _disk_full(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def test_a_full_disk_at_the_final_write_is_one_line_and_keeps_the_old_file(run, tmp_path, monkeypatch):
    import xarray as xr

    path = tmp_path / "run.nc"
    write_atomic(run, path)
    before = path.read_bytes()
    monkeypatch.setattr(xr.Dataset, "to_netcdf", _disk_full)
    with pytest.raises(ParameterError) as err:
        write_atomic(run, path)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"{path}: no space left on the device to write the run file (")
    assert f"free in {tmp_path}" in msg and "the previous run.nc is unchanged" in msg
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["run.nc"]


def test_a_full_disk_keeps_the_checkpoint_and_says_how_to_go_on(run, run_file, tmp_path, monkeypatch):  # noqa: F811
    import xarray as xr

    import hopper_sim.run_file as rf

    out = tmp_path / "run.nc"
    work = rf.checkpoint_dir(out)

    def fake_run(cfg, progress, workdir, resume):
        (Path(workdir) / "checkpoint.pkl").write_bytes(b"state")
        return object()

    def fake_write(rec, path, check=None):
        write_atomic(run, path)

    work.mkdir()
    monkeypatch.setattr(rf, "run_discharge", fake_run)
    monkeypatch.setattr(rf, "write_run", fake_write)
    monkeypatch.setattr(xr.Dataset, "to_netcdf", _disk_full)
    with pytest.raises(ParameterError) as err:
        rf.simulate_to_file(run_file[1], out, resume=True)
    msg = str(err.value)
    assert "\n" not in msg and "no space left" in msg and f"the checkpoint folder {work} is kept" in msg
    assert (work / "checkpoint.pkl").read_bytes() == b"state" and not out.exists()

    def full_at_checkpoint(cfg, progress, workdir, resume):
        raise OSError(errno.ENOSPC, "No space left on device", str(Path(workdir) / "checkpoint.tmp"))

    monkeypatch.setattr(rf, "run_discharge", full_at_checkpoint)
    with pytest.raises(ParameterError) as err:
        rf.simulate_to_file(run_file[1], out, resume=True)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"{work}: no space left on the device to write the checkpoint")
    assert "free in" in msg and "--resume" in msg and (work / "checkpoint.pkl").read_bytes() == b"state"


def test_a_closed_pipe_ends_flux_parts_quietly(run_file):  # noqa: F811
    """``hopper-sim flux-parts RUN | head -0``: no BrokenPipeError traceback, exit 141 (SIGPIPE)."""
    env = dict(os.environ, PYTHONPATH=str(SRC))
    code = "import sys; from hopper_sim.cli import main; sys.exit(main(sys.argv[1:]))"
    child = subprocess.Popen([sys.executable, "-c", code, "flux-parts", str(run_file[0])],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    child.stdout.close()  # the reader is gone before anything is written
    err = child.stderr.read().decode()
    assert child.wait(timeout=120) == 141 and err == ""


@pytest.fixture
def no_rendering(monkeypatch):
    import hopper_sim.figures.movie as movie

    def refuse(*args, **kwargs):
        raise AssertionError("rendering started")
    monkeypatch.setattr(movie.plt, "figure", refuse)


def test_movie_refuses_an_absurd_width_before_rendering(run_file, tmp_path, capsys, no_rendering):  # noqa: F811
    out = tmp_path / "m.mp4"
    _one_line_error(capsys, ["movie", str(run_file[0]), "--out", str(out), "--width", "20000"],
                    "--width = 20000 gives frames of 20000 x", "allowed: at most 8192 pixels a side")
    assert not out.exists()


def test_movie_refuses_a_directory_as_out_before_rendering(run_file, tmp_path, capsys, no_rendering):  # noqa: F811
    _one_line_error(capsys, ["movie", str(run_file[0]), "--out", str(tmp_path)],
                    f"--out = '{tmp_path}' is a directory; allowed: a file path")
