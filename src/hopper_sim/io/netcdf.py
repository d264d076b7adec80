"""One netCDF file per run (xarray + netCDF4): frames, exits, jams, kicks, contact forces,
scalar results, and the resolved scene and provenance as attributes.

Written to a temporary file beside the target and renamed at the end, so a killed run leaves
nothing that looks complete.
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

COMPRESS = {"zlib": True, "complevel": 4, "shuffle": True}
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


def to_dataset(rec) -> xr.Dataset:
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
    }
    for k, (val, units, ln) in scalars.items():
        v[k] = _var((), val, units, ln)
    if rec.frame_time:
        v["time"] = _var(("frame",), np.asarray(rec.frame_time), "s", "time since the plate was removed")
        v["coordinates"] = _var(("frame", "atom", "spatial"), np.stack(rec.frames_pos), "m",
                                "particle centre (NaN once it has left)")
        v["velocities"] = _var(("frame", "atom", "spatial"), np.stack(rec.frames_vel), "m s-1",
                               "particle velocity")
        v["angular_velocity"] = _var(("frame", "atom"), np.stack(rec.frames_omega), "rad s-1",
                                     "angular velocity about z")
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
        "scene": yaml.safe_dump(rec.cfg, sort_keys=False),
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


def write_atomic(ds: xr.Dataset, path):
    """Write ds to path via a temporary file in the same folder and an atomic rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    enc = {}
    for name, var in ds.variables.items():
        e = dict(COMPRESS) if var.ndim > 0 and var.size > 0 else {}
        if var.dtype.kind in "iu":
            e["_FillValue"] = None
        if name in ("coordinates", "velocities", "angular_velocity"):
            e["chunksizes"] = (1,) + var.shape[1:]
        enc[name] = e
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=enc)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_run(path) -> xr.Dataset:
    with xr.open_dataset(path, engine="netcdf4", decode_timedelta=False) as ds:
        return ds.load()


def scene_of(ds) -> dict:
    return yaml.safe_load(ds.attrs["scene"])
