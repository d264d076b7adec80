"""Is this run file a complete, consistent record? Checked before any analysis uses it.

Three checks, each refusing with one line that names the file (``RunFileError``):

- ``open_run``: the file opens and decodes (a missing, truncated or foreign file is named with
  the command that remakes it);
- ``check_run``: it holds everything a run file holds (``io.netcdf.to_dataset``) and what it holds
  is what a simulation can record: a known status, monotone times within the run, exits matching
  the counts, each jam after its interval's restart and an empty time after the last jam and
  restart, so that no flow interval computed from it can be negative; and, with frames, the
  layout of an AMBER trajectory (3 spatial components, the container cell, a ``present`` flag
  and no NaN in the loaded frames);
- ``check_scene_matches``: its embedded scene is the one the config asks for.

``check_run`` also holds the empty time to the exits the scene's own rules allow (below), and
the embedded scene to the keys its readers use. Every refusal ends with the command that remakes
the file (``default_remake``): for a file of the campaign's layout, ``results/<preset>/...``,
``rm`` it and ask snakemake for exactly it, with the ``--configfile`` of that preset.

What the simulation records, and so what must not be refused (``scene.discharge``,
``scene.flow_rules``):

- restarts and jams alternate, ``restart[0] = 0 <= jam[0] <= restart[1] <= jam[1] ...``; a run
  that ends in a jam (or was emptied before the flow resumed) has as many restarts as jams,
  otherwise one more;
- theta > 0: the empty time is when the top particle falls below the outlet, so exits go on
  after it (particles leave ``exit_margin`` below the outlet); no jam is looked for after it;
- theta = 0: the empty time is the last exit before a quiet stretch; jams at or after it, and
  restarts after it, are removed (``FlowMonitor.end_of_flow``), but the kicks are kept, so kicks
  (and ``kick_released`` flags) may lie after the empty time;
- a jam in a flow that never started (outlet blocked at t = 0) is timed at 0, its restart.

So an emptied run's exits after its empty time are bounded (``_check_empty_time``): with
theta > 0 every particle left is below the outlet then and leaves once ``exit_margin`` lower, so
no exit comes later than twice the free fall through ``exit_margin`` from rest plus two checks
(exits and the empty time are seen at checks only); with theta = 0 the empty time is one of the
exits, and at most ``empty.flat_trickle`` flow exits (``flow_rules.flow_exits``: not within
``empty.release_wake`` of a kick) follow it.
"""

from __future__ import annotations

import json
import math
import numbers
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from ..config_tree import flatten_keys  # noqa: F401 (scene.checkpoint imports it from here)

STATUSES = ("emptied", "jammed", "max_time")
ATTRS = ("status", "scene", "dt", "steps", "seed")
# variable -> its dimensions in a run file
VARIABLES = {
    "radius": ("atom",), "mass": ("atom",),
    "exit_time": ("exit",), "exit_particle": ("exit",),
    "jam_time": ("jam",), "jam_detected": ("jam",),
    "restart_time": ("restart",),
    "kick_time": ("kick",), "kick_released": ("kick",), "kick_speed": ("kick",),
    "kick_impulse": ("kick", "xy"), "kick_energy": ("kick",), "kick_energy_fraction": ("kick",),
    "empty_time": (), "end_time": (), "emptied": (), "n_jams": (), "n_kicks": (),
    "residual_particles": (), "discharged_particles": (),
    "atom_types": ("atom",), "wall_segments": ("wall", "endpoints"), "wall_present": ("wall",),
}
# The arch census (io.netcdf.ARCH_VARS), in run files since it was added: checked by
# check_arches, which names an older file and the command that remakes it.
ARCH_VARIABLES = {
    "arch_time": ("arch",), "arch_jam": ("arch",), "arch_kick": ("arch",), "arch_size": ("arch",),
    "arch_span": ("arch",), "arch_max_bond_angle": ("arch",), "arch_load": ("arch",),
    "arch_member": ("arch_member",), "arch_x": ("arch_member",), "arch_y": ("arch_member",),
    "arch_radius": ("arch_member",), "arch_bond_angle": ("arch_member",), "arch_broken": ("arch",),
}
# With frames (a ``frame`` dimension): an AMBER trajectory (io.netcdf). The frame variables
# themselves may be left out of what is checked (the written file's check does not load them).
FRAME_VARIABLES = {
    "time": ("frame",), "cell_origin": ("frame", "cell_spatial"), "cell_lengths": ("frame", "cell_spatial"),
    "cell_angles": ("frame", "cell_angular"),
}
TRAJECTORY = {"coordinates": ("frame", "atom", "spatial"), "velocities": ("frame", "atom", "spatial"),
              "angular_velocity": ("frame", "atom"), "present": ("frame", "atom")}


class RunFileError(ValueError):
    """A run file that cannot be used; its message is one line naming the file."""


# Scene keys the readers of a run file use: key -> what it must be.
SCENE_KEYS = {"hopper.angle": "number >= 0", "hopper.opening": "number > 0", "material.model": "text",
              "seed": "integer >= 0", "empty.exit_margin": "number >= 0",
              "empty.flat_trickle": "integer >= 0", "empty.release_wake": "number >= 0",
              "time.check_interval": "number > 0"}
_REPO_CONFIG = Path(__file__).resolve().parents[3] / "config"


# Set by the workflow (common.smk) for its jobs: {"preset": name, "configfiles": [...]}, the
# config files it was given, which no search of config/ would find when they lie elsewhere.
WORKFLOW_CONFIG_ENV = "HOPPER_SIM_WORKFLOW_CONFIG"


def preset_configfile(name) -> str | None:
    """The config file(s) of preset ``name``: those the running workflow was given
    (``WORKFLOW_CONFIG_ENV``), else the one whose ``preset.name`` is ``name`` in ``config/`` of
    the current folder (where snakemake runs) or of this checkout; None if there is none."""
    try:
        given = json.loads(os.environ.get(WORKFLOW_CONFIG_ENV, "{}"))
    except ValueError:
        given = {}
    if isinstance(given, dict) and given.get("preset") == name and given.get("configfiles"):
        return " ".join(str(f) for f in given["configfiles"])
    for folder in (Path("config"), _REPO_CONFIG):
        if not folder.is_dir():
            continue
        for cfg in sorted(folder.glob("*.yaml")):
            try:
                text = yaml.safe_load(cfg.read_text())
            except (OSError, yaml.YAMLError):
                continue
            preset = text.get("preset") if isinstance(text, dict) else None
            if isinstance(preset, dict) and preset.get("name") == name:
                return str(cfg)
    return None


def default_remake(path) -> str:
    """The command that remakes a file. Of the campaign's layout (``results/<preset>/...``):
    remove it and ask snakemake for exactly it, with the preset's ``--configfile`` (without it
    snakemake would run the default preset's whole campaign); otherwise the ``hopper-sim run``
    that writes it."""
    parts = Path(path).parts
    at = [k for k, part in enumerate(parts[:-2]) if part == "results"]
    if not at:
        return f"hopper-sim run SCENE.yaml --out {path} (SCENE.yaml: the scene it was made from)"
    return f"rm {path} && {snakemake_command(parts[at[-1] + 1], Path(*parts[at[-1]:]))}"


def snakemake_command(preset, target=None) -> str:
    """``snakemake -j2 --configfile CONFIG [TARGET]`` for preset ``preset`` (its config file:
    ``preset_configfile``): the command that makes ``target`` of that preset and no other's."""
    cfg = preset_configfile(preset) or f"CONFIG.yaml (the config file with preset.name {preset})"
    return f"snakemake -j2 --configfile {cfg}" + (f" {target}" if target is not None else "")


def _fail(path, problem, remake=None):
    cmd = remake if remake is not None else default_remake(path)
    raise RunFileError(f"{path}: {problem}; remake it with: {cmd}")


def _reason(exc, path) -> str:
    """What went wrong opening a file, in a few words."""
    if isinstance(exc, FileNotFoundError):
        return "no such file"
    if isinstance(exc, PermissionError):
        return "permission denied"
    if isinstance(exc, IsADirectoryError):
        return "a directory"
    if isinstance(exc, OSError) and exc.strerror:
        text = str(exc.strerror)
        if "HDF error" in text:
            return f"{text}: truncated or damaged"
        if "Unknown file format" in text:
            return f"{text}: not a netCDF file"
        return text
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    text = text.replace(f"'{path}'", "").replace(str(path), "").strip(" :")
    if len(text) > 160:
        text = text[:157] + "..."
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def open_run(path, remake=None) -> xr.Dataset:
    """Open and load a run file (``io.netcdf.read_run``); a file that does not open or decode is
    one RunFileError line naming it and the command that remakes it (default:
    ``default_remake``)."""
    from .netcdf import read_run

    cmd = remake if remake is not None else default_remake(path)
    p = Path(path)
    reason = None
    if not p.exists():
        reason = "no such file"
    elif p.is_dir():
        reason = "a directory"
    else:
        try:
            return read_run(path)
        except (OSError, ValueError, KeyError, RuntimeError, IndexError, TypeError,
                AttributeError) as exc:
            reason = _reason(exc, path)
    raise RunFileError(f"{path}: not a readable run file ({reason}); remake it with: {cmd}")


def _fmt(*values) -> list[str]:
    """Values as short strings, with enough digits to tell different values apart."""
    for digits in range(4, 18):
        out = [f"{float(v):.{digits}g}" for v in values]
        if len(set(out)) == len(set(float(v) for v in values)):
            return out
    return [repr(float(v)) for v in values]


def _first_decrease(a):
    """Index k of the first a[k] < a[k-1], or None."""
    bad = np.flatnonzero(np.diff(a) < 0)
    return int(bad[0]) + 1 if bad.size else None


def _times(ds, name, end, path, remake, what):
    """A time array: finite, non-decreasing, within [0, end]."""
    a = np.asarray(ds[name].values, float)
    if not np.all(np.isfinite(a)):
        k = int(np.flatnonzero(~np.isfinite(a))[0])
        _fail(path, f"{name}[{k}] is {a[k]}, not a finite time", remake)
    k = _first_decrease(a)
    if k is not None:
        x, y = _fmt(a[k], a[k - 1])
        _fail(path, f"{name} is not non-decreasing: {what} {k} at {x} s comes after {what} {k - 1} "
                    f"at {y} s", remake)
    if a.size and a[0] < 0:
        _fail(path, f"{name}[0] is {_fmt(a[0])[0]} s, before the release at t = 0", remake)
    if a.size and a[-1] > end:
        x, y = _fmt(a[-1], end)
        _fail(path, f"{name}[{a.size - 1}] is {x} s, after the end of the run at {y} s", remake)
    return a


def _int_scalar(ds, name, path, remake):
    v = np.asarray(ds[name].values)
    if v.dtype.kind not in "iub":
        fv = float(v)
        if not (np.isfinite(fv) and fv == int(fv)):
            _fail(path, f"{name} is {fv}, not a whole number", remake)
    return int(v)


def check_run(ds, path, remake=None):
    """Refuse (RunFileError, one line naming the file and the failed check with its numbers) a
    run that is not a complete, consistent record of a simulation; return None if it is."""
    try:
        _check_run(ds, path, remake)
    except RunFileError:
        raise
    except (TypeError, ValueError, KeyError, IndexError) as exc:  # e.g. text where numbers belong
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        _fail(path, f"values of the wrong kind ({type(exc).__name__}: {text[:160]})", remake)


@dataclass
class _RunUnderCheck:
    """A run file under check, and what the checks so far found sound that later ones read."""
    ds: xr.Dataset
    path: object
    remake: str | None
    status: str | None = None
    scene: dict | None = None
    end: float | None = None
    exits: np.ndarray | None = None
    jams: np.ndarray | None = None
    restarts: np.ndarray | None = None

    def fail(self, problem):
        _fail(self.path, problem, self.remake)

    def times(self, name, what):
        return _times(self.ds, name, self.end, self.path, self.remake, what)

    def whole(self, name):
        return _int_scalar(self.ds, name, self.path, self.remake)


def _plural(names) -> str:
    return f"{'s' if len(names) > 1 else ''} {', '.join(names)}"


def _has_attributes_and_variables(run):
    ds = run.ds
    missing = [a for a in ATTRS if a not in ds.attrs]
    if missing:
        run.fail(f"missing attribute{_plural(missing)}")
    missing = [v for v in VARIABLES if v not in ds.variables]
    if missing:
        run.fail(f"missing variable{_plural(missing)}")
    for name, dims in VARIABLES.items():
        if tuple(ds[name].dims) != dims:
            run.fail(f"{name} has dimensions {tuple(ds[name].dims)}, expected {dims}")


def _known_status(run):
    status = run.ds.attrs["status"]
    if not isinstance(status, str) or status not in STATUSES:
        run.fail(f"status {status!r} is not one of {', '.join(STATUSES)}")
    run.status = status


def _readable_scene(run):
    try:
        scene = yaml.safe_load(run.ds.attrs["scene"])
    except (yaml.YAMLError, TypeError, AttributeError):
        scene = None
    if not isinstance(scene, dict):
        run.fail("the scene attribute is not a YAML mapping")
    _check_scene_keys(scene, run.path, run.remake)
    run.scene = scene


def _step_attributes(run):
    """dt > 0 and steps >= 0."""
    for attr in ("dt", "steps"):
        try:
            val = float(run.ds.attrs[attr])
        except (TypeError, ValueError):
            val = float("nan")
        if not (np.isfinite(val) and (val > 0 if attr == "dt" else val >= 0)):
            run.fail(f"attribute {attr} is {run.ds.attrs[attr]!r}, expected a "
                     f"{'positive' if attr == 'dt' else 'non-negative'} number")


def _particles(run):
    """At least one particle, each of positive radius and mass."""
    if run.ds.sizes["atom"] == 0:
        run.fail("the run has no particles (atom dimension of size 0)")
    for name in ("radius", "mass"):
        a = np.asarray(run.ds[name].values, float)
        if not np.all(np.isfinite(a) & (a > 0)):
            k = int(np.flatnonzero(~(np.isfinite(a) & (a > 0)))[0])
            run.fail(f"{name}[{k}] is {a[k]}, not a positive number")


def _end_time(run):
    end = float(run.ds.end_time)
    if not (np.isfinite(end) and end >= 0):
        run.fail(f"end_time is {end} s, not a finite non-negative time")
    run.end = end


def _exits(run):
    """Exit times within the run, each of a particle of the run that leaves once."""
    n = run.ds.sizes["atom"]
    run.exits = run.times("exit_time", "exit")
    who = np.asarray(run.ds.exit_particle.values)
    if who.dtype.kind not in "iu":
        run.fail(f"exit_particle has type {who.dtype}, expected integer particle indices")
    if who.size and (who.min() < 0 or who.max() >= n):
        k = int(np.flatnonzero((who < 0) | (who >= n))[0])
        run.fail(f"exit_particle[{k}] is {int(who[k])}, outside the particles 0..{n - 1}")
    uniq, counts = np.unique(who, return_counts=True)
    if np.any(counts > 1):
        p = int(uniq[counts > 1][0])
        run.fail(f"particle {p} leaves {int(counts[uniq == p][0])} times in exit_particle")


def _particle_counts(run):
    """The discharged particles are the exits; with the residual ones, every particle."""
    n = run.ds.sizes["atom"]
    discharged, residual = run.whole("discharged_particles"), run.whole("residual_particles")
    if discharged != run.exits.size:
        run.fail(f"discharged_particles is {discharged} but {run.exits.size} exits are recorded")
    if residual < 0 or residual + discharged != n:
        run.fail(f"residual_particles {residual} + discharged_particles {discharged} = "
                 f"{residual + discharged}, not the {n} particles of the run")


def _event_times(run):
    """The jam and kick counts match their times; jam, restart and kick times within the run."""
    ds = run.ds
    n_jams, n_kicks = run.whole("n_jams"), run.whole("n_kicks")
    if n_jams != ds.sizes["jam"]:
        run.fail(f"n_jams is {n_jams} but {ds.sizes['jam']} jam times are recorded")
    if n_kicks != ds.sizes["kick"]:
        run.fail(f"n_kicks is {n_kicks} but {ds.sizes['kick']} kick times are recorded")
    run.jams = run.times("jam_time", "jam")
    run.restarts = run.times("restart_time", "restart")
    run.times("kick_time", "kick")
    released = np.asarray(ds.kick_released.values)
    if released.size and not np.all(np.isin(released, (0, 1))):
        run.fail(f"kick_released holds {sorted(set(released.tolist()) - {0, 1})}, expected 0 or 1")


def _jam_detection(run):
    """Each jam detected after it happened and before the run's end."""
    detected = np.asarray(run.ds.jam_detected.values, float)
    if not np.all(np.isfinite(detected)):
        k = int(np.flatnonzero(~np.isfinite(detected))[0])
        run.fail(f"jam_detected[{k}] is {detected[k]}, not a finite time")
    early = np.flatnonzero(detected < run.jams)
    if early.size:
        k = int(early[0])
        x, y = _fmt(detected[k], run.jams[k])
        run.fail(f"jam {k} is detected at {x} s, before it happened at {y} s")
    late = np.flatnonzero(detected > run.end)
    if late.size:
        k = int(late[0])
        x, y = _fmt(detected[k], run.end)
        run.fail(f"jam {k} is detected at {x} s, after the end of the run at {y} s")


def _flow_intervals(run):
    """Restarts and jams alternate from a restart at t = 0 (the module's docstring)."""
    jams, restarts = run.jams, run.restarts
    if restarts.size == 0 or restarts[0] != 0.0:
        first = "none" if restarts.size == 0 else f"{_fmt(restarts[0])[0]} s"
        run.fail(f"the first flow interval must start at t = 0, restart_time[0] is {first}")
    if restarts.size not in (jams.size, jams.size + 1):
        run.fail(f"{restarts.size} restarts for {jams.size} jams: each flow interval starts at "
                 f"a restart and all but the last end in a jam")
    for k in range(jams.size):
        if jams[k] < restarts[k]:
            x, y = _fmt(jams[k], restarts[k])
            run.fail(f"jam {k} at {x} s is before the restart of its flow interval at {y} s")
        if k + 1 < restarts.size and restarts[k + 1] < jams[k]:
            x, y = _fmt(restarts[k + 1], jams[k])
            run.fail(f"restart {k + 1} at {x} s is before the jam {k} it follows at {y} s")


def _outcome(run):
    """The emptied flag agrees with the status; an emptied run's empty time lies after its last
    jam and restart and fits its exits, any other run's is NaN."""
    emptied = run.whole("emptied")
    status = run.status
    if emptied not in (0, 1):
        run.fail(f"emptied is {emptied}, expected 0 or 1")
    if bool(emptied) != (status == "emptied"):
        run.fail(f"emptied is {emptied} but the status is {status!r}")
    empty = float(run.ds.empty_time)
    if status != "emptied":
        if not np.isnan(empty):
            run.fail(f"a run with status {status!r} has empty_time {_fmt(empty)[0]} s, expected NaN "
                     f"(not emptied)")
        return
    if not np.isfinite(empty):
        run.fail(f"an emptied run has empty_time {empty}")
    if empty < 0 or empty > run.end:
        x, y = _fmt(empty, run.end)
        run.fail(f"empty_time {x} s is outside the run, [0, {y}] s")
    if run.jams.size and empty < run.jams[-1]:
        x, y = _fmt(empty, run.jams[-1])
        run.fail(f"empty_time {x} s is before the last jam at {y} s")
    if empty < run.restarts[-1]:
        x, y = _fmt(empty, run.restarts[-1])
        run.fail(f"empty_time {x} s is before the last restart at {y} s")
    _check_empty_time(run.ds, run.scene, run.exits, empty, run.path, run.remake)


def _frames(run):
    """Frame times within the run; with frames, the AMBER layout."""
    if "time" in run.ds.variables:
        run.times("time", "frame")
    if "frame" in run.ds.dims:
        _check_trajectory(run.ds, run.path, run.remake)


# check_run's checks, in order: each refuses with one line, and may record on the run what it
# found sound for the checks after it (the status, the scene, the end time, the event times).
RUN_CHECKS = (_has_attributes_and_variables, _known_status, _readable_scene, _step_attributes,
              _particles, _end_time, _exits, _particle_counts, _event_times, _jam_detection,
              _flow_intervals, _outcome, _frames)


def _check_run(ds, path, remake):
    run = _RunUnderCheck(ds, path, remake)
    for check in RUN_CHECKS:
        check(run)


def _check_scene_keys(scene, path, remake):
    """The embedded scene has the keys its readers use, each of its kind."""
    flat = flatten_keys(scene)
    for key, kind in SCENE_KEYS.items():
        if key not in flat:
            _fail(path, f"the embedded scene has no {key} (a run file of an older format?)", remake)
        v = flat[key]
        if kind == "text":
            ok = isinstance(v, str)
        else:
            ok = _is_number(v) and math.isfinite(v) and (v > 0 if kind.endswith("> 0") else v >= 0)
            ok = ok and (not kind.startswith("integer") or float(v) == int(v))
        if not ok:
            _fail(path, f"the embedded scene has {key} = {v!r}, expected a finite {kind}"
                  if kind != "text" else f"the embedded scene has {key} = {v!r}, expected text", remake)


def _check_empty_time(ds, scene, exits, empty, path, remake):
    """An emptied run's exits after its empty time: no more than its scene's rules allow (see
    the module's docstring)."""
    from ..scene.flow_rules import flow_exits
    from ..thesis import STANDARD_GRAVITY

    rules = scene["empty"]
    after = exits[exits > empty]
    if float(scene["hopper"]["angle"]) > 0:
        check = float(scene["time"]["check_interval"])
        fall = 2.0 * math.sqrt(2.0 * float(rules["exit_margin"]) / STANDARD_GRAVITY) + 2.0 * check
        if after.size and after[-1] - empty > fall:
            x, y, z = _fmt(empty, after[-1], after[-1] - empty)
            _fail(path, f"empty_time {x} s is too early for its exits: {after.size} of {exits.size} "
                        f"come after it, the last at {y} s, {z} s later, more than the {fall:.3g} s "
                        f"allowed (theta > 0: twice the fall through empty.exit_margin = "
                        f"{rules['exit_margin']:g} m plus two checks)", remake)
        return
    if exits.size and not np.any(exits == empty):
        _fail(path, f"empty_time {_fmt(empty)[0]} s is none of the exit times (theta = 0: the empty "
                    f"time is the last exit before a quiet stretch)", remake)
    flow = flow_exits(after, np.asarray(ds.kick_time.values, float), float(rules["release_wake"]))
    if flow.size > int(rules["flat_trickle"]):
        _fail(path, f"empty_time {_fmt(empty)[0]} s is too early for its exits: {flow.size} flow exits "
                    f"come after it, more than empty.flat_trickle = {int(rules['flat_trickle'])} "
                    f"(theta = 0: the empty time is the last exit before a quiet stretch)", remake)


def _check_trajectory(ds, path, remake):
    """The AMBER layout of a run with frames (io.netcdf): what OVITO and ASE need to read it."""
    if ds.attrs.get("Conventions") != "AMBER":
        _fail(path, f"a run with frames has Conventions {ds.attrs.get('Conventions')!r}, expected 'AMBER' "
                    f"(a run file of an older layout?)", remake)
    missing = [v for v in FRAME_VARIABLES if v not in ds.variables]
    if missing:
        _fail(path, f"missing variable{_plural(missing)}", remake)
    if "time" not in ds.coords:
        _fail(path, "time is not a coordinate of the frames", remake)
    present = {k: d for k, d in TRAJECTORY.items() if k in ds.variables}
    for name, dims in {**FRAME_VARIABLES, **present}.items():
        if tuple(ds[name].dims) != dims:
            _fail(path, f"{name} has dimensions {tuple(ds[name].dims)}, expected {dims}", remake)
    if ds.sizes.get("spatial") != 3:
        _fail(path, f"the spatial dimension has size {ds.sizes.get('spatial')}, expected 3 (x, y, z)", remake)
    if present and set(present) != set(TRAJECTORY):
        gone = sorted(set(TRAJECTORY) - set(present))
        _fail(path, f"frames without {', '.join(gone)}", remake)
    if present:
        for name in ("coordinates", "velocities", "angular_velocity"):
            a = np.asarray(ds[name].values)
            if not np.all(np.isfinite(a)):
                k = int(np.flatnonzero(~np.isfinite(a).reshape(a.shape[0], -1).all(axis=1))[0])
                _fail(path, f"{name} of frame {k} is not finite (particles that have left are parked, "
                            f"never NaN)", remake)
        flags = np.asarray(ds.present.values)
        if not np.all(np.isin(flags, (0, 1))):
            _fail(path, "present holds values other than 0 and 1", remake)
        if np.any(np.diff(flags.astype(np.int8), axis=0) > 0):
            k = int(np.flatnonzero((np.diff(flags.astype(np.int8), axis=0) > 0).any(axis=1))[0]) + 1
            _fail(path, f"a particle that has left is present again in frame {k}", remake)
        left = np.flatnonzero(flags[-1] == 0)
        stray = np.setdiff1d(left, np.asarray(ds.exit_particle.values))
        if stray.size:
            _fail(path, f"particle {int(stray[0])} is not present in the last frame but never left "
                        f"(exit_particle)", remake)
        z = np.asarray(ds.coordinates.values[..., 2])
        if np.any(z != 0):
            _fail(path, "coordinates have z != 0 in a 2D run", remake)


def _is_number(v):
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _same(a, b):
    if _is_number(a) and _is_number(b):
        a, b = float(a), float(b)
        return a == b or (np.isnan(a) and np.isnan(b))
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        fa, fb = flatten_keys(a), flatten_keys(b)
        return fa.keys() == fb.keys() and all(_same(fa[k], fb[k]) for k in fa)
    return type(a) is type(b) and a == b


def _show(v) -> str:
    if _is_number(v):
        return _fmt(v)[0]
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, (list, tuple, dict)):
        return yaml.safe_dump(v, default_flow_style=True, width=10**6).strip()
    return str(v)


def check_scene_matches(ds, expected: dict, path, ignore=("threads",), remake=None):
    """Refuse a run whose embedded scene differs from the resolved scene the config asks for,
    naming the first differing dotted key with both values (numbers compared as floats; a key
    missing on either side differs). Keys in ``ignore`` (and below them) are not compared."""
    from ..fingerprint import result_scene
    from .netcdf import scene_of

    try:
        found = scene_of(ds)
    except (KeyError, yaml.YAMLError, TypeError, AttributeError):
        found = None
    if not isinstance(found, dict):
        _fail(path, "the run has no readable embedded scene", remake)
    # Keys that never change a result (threads, checkpoint interval) are not stored in a run.
    have, want = flatten_keys(result_scene(found)), flatten_keys(result_scene(expected))
    skip = tuple(ignore)

    def ignored(key):
        return any(key == i or key.startswith(i + ".") for i in skip)

    for key in list(want) + [k for k in have if k not in want]:
        if ignored(key):
            continue
        if key not in have:
            _fail(path, f"scene key {key} is missing in the file but {_show(want[key])} in the config",
                  remake)
        if key not in want:
            _fail(path, f"scene key {key} is {_show(have[key])} in the file but missing in the config",
                  remake)
        if not _same(have[key], want[key]):
            a, b = have[key], want[key]
            sa, sb = (_fmt(a, b) if _is_number(a) and _is_number(b) else (_show(a), _show(b)))
            _fail(path, f"scene key {key} is {sa} in the file but {sb} in the config", remake)


def check_arches(ds, path, remake=None):
    """The arch census of a run file (``ARCH_VARIABLES``) is there and consistent: member counts
    that add up, each census of a jam the file has. An older file without it is one RunFileError
    line naming it and the way to recompute it (the census is taken during the simulation)."""
    missing = [v for v in ARCH_VARIABLES if v not in ds.variables]
    if missing:
        cmd = remake if remake is not None else (
            f"rm {path} && snakemake -j2 (or hopper-sim run SCENE.yaml --out {path}, SCENE.yaml "
            "holding the file's scene attribute)")
        raise RunFileError(f"{path}: no arch census (written before runs recorded one; missing "
                           f"{', '.join(missing[:3])}{', ...' if len(missing) > 3 else ''}); "
                           f"recompute it by rerunning the run: {cmd}")
    for name, dims in ARCH_VARIABLES.items():
        if tuple(ds[name].dims) != dims:
            _fail(path, f"{name} has dimensions {tuple(ds[name].dims)}, not {dims}", remake)
    sizes = np.asarray(ds.arch_size.values, np.int64)
    if (sizes < 0).any() or int(sizes.sum()) != ds.sizes.get("arch_member", 0):
        _fail(path, f"the arch sizes add up to {int(sizes.sum())} members but arch_member holds "
                    f"{ds.sizes.get('arch_member', 0)}", remake)
    jams = np.asarray(ds.arch_jam.values, np.int64)
    if jams.size and (jams.min() < 0 or (np.diff(jams) < 0).any()):
        _fail(path, "arch_jam is not a non-decreasing list of jam indices", remake)
