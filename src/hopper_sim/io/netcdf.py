"""One netCDF file per run (xarray + netCDF4): frames, exits, jams, kicks, contact forces,
scalar results, and the resolved scene, its hash and provenance as attributes.

Written to a temporary file beside the target, checked to open, and renamed at the end, so a
killed run leaves nothing that looks complete. Frames stream from their spool on disk
(``io.frames``) a block at a time, so writing does not hold a long run in memory.
"""

from __future__ import annotations

import datetime
import json
import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from .. import __version__
from ..fingerprint import PHYSICS, code_fingerprint, result_scene, scene_hash

COMPRESS = {"zlib": True, "complevel": 4, "shuffle": True}
FRAME_BLOCK = 64  # frames written per block when streaming from the spool
# Attributes that differ between two runs of the same scene (when and how fast it ran).
TIMING_ATTRS = ("created", "wall_time_s", "particle_steps_per_second", "threads", "resumed",
                "checkpoint_interval", "git_commit")
TIMING_VARS = ("wall_time", "particle_steps_per_second")
# name: (dims, spool field, units, long name)
FRAME_VARS = {
    "coordinates": (("frame", "atom", "spatial"), "pos", "m", "particle centre (NaN once it has left)"),
    "velocities": (("frame", "atom", "spatial"), "vel", "m s-1", "particle velocity"),
    "angular_velocity": (("frame", "atom"), "omega", "rad s-1", "angular velocity about z"),
}
FLAG_SNAPSHOT = {"flow": 0, "jam": 1}


def _var(dims, data, units, long_name, **attrs):
    return xr.Variable(dims, data, {"units": units, "long_name": long_name, **attrs})


def provenance():
    import netCDF4
    import numba
    import scipy

    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                                text=True, timeout=5).stdout.strip() or "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        commit += "+dirty" if dirty and commit != "unknown" else ""
    except (OSError, subprocess.SubprocessError):
        commit = "unknown"
    return {
        "hopper_sim_version": __version__,
        "git_commit": commit,
        "versions": json.dumps({"numpy": np.__version__, "numba": numba.__version__,
                                "scipy": scipy.__version__, "xarray": xr.__version__,
                                "netCDF4": netCDF4.__version__}),
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def to_dataset(rec, frames=True) -> xr.Dataset:
    """The run as a dataset; ``frames=False`` leaves the frames on their spool (see write_run)."""
    exit_p = np.asarray(rec.exit_particle, np.int64)
    v = {
        "radius": _var(("atom",), rec.radius, "m", "particle radius"),
        "mass": _var(("atom",), rec.mass, "kg", "particle mass"),
        "exit_time": _var(("exit",), np.asarray(rec.exit_time, float), "s",
                          "time a particle left the simulation below the outlet"),
        "exit_particle": _var(("exit",), exit_p, "1", "index of the particle that left"),
        "exit_radius": _var(("exit",), rec.radius[exit_p] if exit_p.size else np.zeros(0), "m",
                            "radius of the particle that left"),
        "exit_mass": _var(("exit",), rec.mass[exit_p] if exit_p.size else np.zeros(0), "kg",
                          "mass of the particle that left"),
        "jam_time": _var(("jam",), np.asarray(rec.jam_time, float), "s",
                         "time the flow stopped in a jam (its last exit)"),
        "jam_detected": _var(("jam",), np.asarray(rec.jam_detected, float), "s",
                             "time the jam was detected"),
        "restart_time": _var(("restart",), np.asarray(rec.restart_time, float), "s",
                             "start of each flow interval (t = 0 or the kick that released it)"),
        "kick_time": _var(("kick",), np.asarray(rec.kick_time, float), "s", "time of each kick"),
        "kick_released": _var(("kick",), np.asarray(rec.kick_released, np.int8), "1",
                              "1 if flow resumed after this kick", flag_values=[0, 1]),
        "kick_speed": _var(("kick",), np.asarray(rec.kick_speed, float), "m s-1",
                           f"speed each particle was given ({rec.cfg['jam']['release']}; jam.release)"),
        "kick_impulse": _var(("kick", "spatial"), np.asarray(rec.kick_impulse, float).reshape(-1, 2),
                             "kg m s-1", "momentum given, summed over the particles (x, y)"),
        "kick_energy": _var(("kick",), np.asarray(rec.kick_energy, float), "J",
                            "kinetic energy the kick or tap added"),
        "kick_energy_fraction": _var(("kick",), np.asarray(rec.kick_energy_fraction, float), "1",
                                     "added energy over M g d of the bed left (jam.max_energy caps it)"),
    }
    scalars = {
        "empty_time": (rec.empty_time, "s", "empty time (NaN if not emptied)"),
        "end_time": (rec.end_time, "s", "simulated discharge time at the end of the run"),
        "emptied": (int(rec.emptied), "1", "1 if the hopper emptied, 0 if censored"),
        "n_jams": (len(rec.jam_time), "1", "number of jams"),
        "n_kicks": (len(rec.kick_time), "1", "number of kicks"),
        "residual_particles": (rec.residual, "1", "particles left in the hopper at the end"),
        "discharged_particles": (len(rec.exit_time), "1", "particles that left"),
        "mass_discharged": (float(np.sum(rec.mass[exit_p])) if exit_p.size else 0.0, "kg",
                            "mass that left the hopper"),
        "fill_time": (rec.fill_time, "s", "simulated time the fill took to settle"),
        "wall_time": (rec.wall_time, "s", "wall-clock time of the run"),
        "particle_steps_per_second": (rec.particle_steps / max(rec.wall_time, 1e-12), "s-1",
                                      "particle-steps per wall-clock second"),
        "max_overlap_ratio": (rec.max_overlap, "1", "largest overlap over the smaller radius"),
        "max_overlap_time": (rec.max_overlap_time, "s",
                             "when the largest overlap was reached (negative: during the fill)"),
        "max_overlap_x": (rec.max_overlap_position[0], "m", "where: x of the particle"),
        "max_overlap_y": (rec.max_overlap_position[1], "m", "where: y of the particle"),
        "deep_contacts_max": (rec.deep_contacts_max, "1",
                              "most contacts deeper than overlap.record of the smaller radius at one step"),
    }
    for k, (val, units, ln) in scalars.items():
        v[k] = _var((), val, units, ln)
    if rec.frame_time:
        v["time"] = _var(("frame",), np.asarray(rec.frame_time, float), "s",
                         "time since the plate was removed")
        v["deep_contacts"] = _var(("frame",), np.asarray(rec.frame_deep_contacts, np.int64), "1",
                                  "contacts deeper than overlap.record of the smaller radius")
        if frames:
            for name, (dims, field, units, ln) in FRAME_VARS.items():
                v[name] = _var(dims, np.array(rec.frames.array(field)), units, ln)
    if rec.snapshots:
        sizes = [s[2]["i"].size for s in rec.snapshots]
        cat = {k: np.concatenate([s[2][k] for s in rec.snapshots]) for k in ("i", "j", "fn", "ft", "x", "y")}
        v["snapshot_time"] = _var(("snapshot",), np.array([s[0] for s in rec.snapshots]), "s",
                                  "time of a contact-force snapshot")
        v["snapshot_kind"] = _var(("snapshot",), np.array([FLAG_SNAPSHOT[s[1]] for s in rec.snapshots], np.int8),
                                  "1", "snapshot taken while flowing (0) or at a jam (1)",
                                  flag_values=[0, 1], flag_meanings="flow jam")
        v["snapshot_coordinates"] = _var(("snapshot", "atom", "spatial"),
                                         np.stack([s[3] for s in rec.snapshots]), "m",
                                         "particle centres at the snapshot (NaN once left)")
        v["contact_snapshot"] = _var(("contact",), np.repeat(np.arange(len(sizes)), sizes), "1",
                                     "snapshot a contact belongs to")
        v["contact_i"] = _var(("contact",), cat["i"], "1", "first particle of the contact")
        v["contact_j"] = _var(("contact",), cat["j"], "1",
                              "second particle, or -1 - wall index for a wall contact")
        v["contact_fn"] = _var(("contact",), cat["fn"], "N", "normal contact force")
        v["contact_ft"] = _var(("contact",), cat["ft"], "N", "tangential contact force")
        v["contact_x"] = _var(("contact",), cat["x"], "m", "contact point x")
        v["contact_y"] = _var(("contact",), cat["y"], "m", "contact point y")
    ds = xr.Dataset(v)
    ds.attrs.update(provenance())
    ds.attrs.update({
        "title": "hopper_sim discharge run",
        # The scene as it decides the result, without the keys that never change one
        # (fingerprint.NOT_RESULT_KEYS; threads and checkpoint interval are attributes of their
        # own), keys sorted: one text per scene, however it was given.
        "scene": yaml.safe_dump(result_scene(rec.cfg), sort_keys=True),
        "checkpoint_interval": -1.0 if rec.cfg["output"]["checkpoint_interval"] is None
        else rec.cfg["output"]["checkpoint_interval"],
        "scene_hash": scene_hash(rec.cfg),
        "physics_code": code_fingerprint(*PHYSICS),
        "resumed": rec.resumed,
        "seed": rec.cfg["seed"],
        "angle_deg": rec.cfg["hopper"]["angle"],
        "opening_m": rec.cfg["hopper"]["opening"],
        "model": rec.cfg["material"]["model"],
        "status": rec.status,
        "dt": rec.dt,
        "steps": rec.steps,
        "damping": rec.damping,
        "yield_force": rec.yield_force if np.isfinite(rec.yield_force) else -1.0,
        "threads": rec.cfg["threads"],
        "wall_time_s": rec.wall_time,
        "particle_steps_per_second": rec.particle_steps / max(rec.wall_time, 1e-12),
    })
    return ds


def write_run(rec, path, check=None):
    """The run file of a record, frames streamed from its spool; see write_atomic."""
    write_atomic(to_dataset(rec, frames=False), path, rec=rec, check=check)


def write_atomic(ds: xr.Dataset, path, rec=None, check=None):
    """Write ds (and the spooled frames of ``rec``) to path via a temporary file in the same
    folder, check that it opens (and passes ``check(ds, path)``), then rename it: the file
    appears complete or not at all, readable as the umask allows (not mkstemp's 0600)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    enc = {}
    for name, var in ds.variables.items():
        e = dict(COMPRESS) if var.ndim > 0 and var.size > 0 else {}
        if var.dtype.kind in "iu":
            e["_FillValue"] = None
        if name in FRAME_VARS:
            e["chunksizes"] = (1,) + var.shape[1:]
        enc[name] = e
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=enc)
        if rec is not None and rec.frame_time and rec.frames is not None:
            _append_frames(tmp, rec)
        _check_opens(tmp, path, check)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _append_frames(tmp, rec):
    import netCDF4

    n = rec.radius.size
    with netCDF4.Dataset(tmp, "a") as nc:
        if "spatial" not in nc.dimensions:
            nc.createDimension("spatial", 2)
        count = len(rec.frame_time)
        for name, (dims, field, units, ln) in FRAME_VARS.items():
            shape = (1, n) + ((2,) if "spatial" in dims else ())
            var = nc.createVariable(name, "f4", dims, fill_value=np.float32(np.nan),
                                    chunksizes=shape, **COMPRESS)
            var.units, var.long_name = units, ln
            src = rec.frames.array(field)
            for lo in range(0, count, FRAME_BLOCK):
                var[lo:lo + FRAME_BLOCK] = src[lo:lo + FRAME_BLOCK]


def _check_opens(tmp, path, check):
    """Reopen what was written (its scalars and the last frame): a broken write fails here."""
    with xr.open_dataset(tmp, engine="netcdf4", decode_timedelta=False) as ds:
        small = ds[[k for k in ds.variables if k not in FRAME_VARS]].load()
        small.attrs.update(ds.attrs)
        if "coordinates" in ds:
            ds.coordinates[-1].load()
        if check is not None:
            check(small, path)


def read_run(path) -> xr.Dataset:
    with xr.open_dataset(path, engine="netcdf4", decode_timedelta=False) as ds:
        return ds.load()


def scene_of(ds) -> dict:
    return yaml.safe_load(ds.attrs["scene"])
