"""One netCDF file per run (xarray + netCDF4): frames, exits, jams, kicks, contact forces,
scalar results, the walls, and the resolved scene, its hash and provenance as attributes.

A run with frames is an AMBER netCDF trajectory (https://ambermd.org/netcdf/nctraj.xhtml) that
particle tools (OVITO, ASE) open as it is: ``Conventions = "AMBER"``, ``coordinates`` and
``velocities`` of ``(frame, atom, spatial)`` with ``spatial`` = x, y, z and z = 0, the container
as the cell (``cell_origin``, ``cell_lengths``, ``cell_angles``), ``time`` a coordinate of the
frame dimension, ``radius`` and ``atom_types`` (the size class) per atom. Two things differ from
AMBER's units, since no reader tried converts them: lengths are in m and times in s (SI, as in
the rest of the file; AMBER says angstrom and picosecond). A particle that has left is parked
at ``parked_position`` (outside the cell, velocity and spin 0) with ``present`` = 0: never NaN.
``positions`` and ``velocities`` below give the project's readers the x-y frame with NaN for
the particles that have left, as the frames were before.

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
from ..errors import ParameterError
from ..fingerprint import LOADED_PHYSICS_CODE, result_scene, scene_hash
from ..outputs import disk_full, is_disk_full

COMPRESS = {"zlib": True, "complevel": 4, "shuffle": True}
FRAME_BLOCK = 64  # frames written per block when streaming from the spool
# Attributes that differ between two runs of the same scene (when and how fast it ran).
TIMING_ATTRS = ("created", "wall_time_s", "particle_steps_per_second", "threads", "resumed",
                "checkpoint_interval", "git_commit")
TIMING_VARS = ("wall_time", "particle_steps_per_second")
# name: (dims, spool field, units, long name); frames_block turns the spool's fields into them
FRAME_VARS = {
    "coordinates": (("frame", "atom", "spatial"), "pos", "m",
                    "particle centre, z = 0 (at parked_position once it has left, see present)"),
    "velocities": (("frame", "atom", "spatial"), "vel", "m s-1",
                   "particle velocity, z = 0 (0 once it has left)"),
    "angular_velocity": (("frame", "atom"), "omega", "rad s-1", "angular velocity about z (0 once it has left)"),
    "present": (("frame", "atom"), "pos", "1", "1 while the particle is in the hopper, 0 once it has left"),
}
FRAME_DTYPES = {"coordinates": np.float32, "velocities": np.float32, "angular_velocity": np.float32,
                "present": np.int8}
FLAG_SNAPSHOT = {"flow": 0, "jam": 1}
AMBER_ATTRS = {"Conventions": "AMBER", "ConventionVersion": "1.0", "program": "hopper_sim",
               "programVersion": __version__}
# AMBER's label variables, (dims, labels, long name): written as char arrays by netCDF4 (xarray
# would add a string dimension to ``spatial``).
LABELS = {
    "spatial": (("spatial",), ["x", "y", "z"], "names of the spatial components"),
    "cell_spatial": (("cell_spatial",), ["a", "b", "c"], "names of the cell lengths"),
    "cell_angular": (("cell_angular", "label"), ["alpha", "beta", "gamma"], "names of the cell angles"),
}


def _var(dims, data, units, long_name, **attrs):
    return xr.Variable(dims, data, {"units": units, "long_name": long_name, **attrs})


def _git_commit():
    """The checkout's commit (``+dirty`` with uncommitted edits of tracked files), or unknown."""
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                                text=True, timeout=5).stdout.strip() or "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return commit + ("+dirty" if dirty and commit != "unknown" else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


# Read when the code is loaded, as LOADED_PHYSICS_CODE is: a run that outlives a commit or a
# pull is labelled with the commit it ran, not the one checked out when its file is written.
LOADED_COMMIT = _git_commit()


def provenance():
    import netCDF4
    import numba
    import scipy

    return {
        "hopper_sim_version": __version__,
        "git_commit": LOADED_COMMIT,
        "versions": json.dumps({"numpy": np.__version__, "numba": numba.__version__,
                                "scipy": scipy.__version__, "xarray": xr.__version__,
                                "netCDF4": netCDF4.__version__}),
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def size_classes(radius, diameters):
    """1 + the index of the scene's mode (``particles.diameters``) nearest each particle's
    diameter, in log: the size class, AMBER's ``atom_types``."""
    d = np.log(2 * np.asarray(radius, float))[:, None]
    modes = np.log(np.asarray(diameters, float))[None, :]
    return (1 + np.argmin(np.abs(d - modes), axis=1)).astype(np.int32)


def container_box(rec):
    """(origin, lengths, parked position) in m, each x, y, z: the cell spans the walls and the
    strip below the outlet where particles are still followed (down to empty.exit_margin); a
    particle that has left waits below it."""
    seg = np.asarray(rec.wall_segments, float)
    xs, ys = seg[:, [0, 2]], seg[:, [1, 3]]
    x0, x1 = float(xs.min()), float(xs.max())
    y0 = min(float(ys.min()), -float(rec.cfg["empty"]["exit_margin"]))
    y1 = float(ys.max())
    origin = np.array([x0, y0, 0.0])
    lengths = np.array([x1 - x0, y1 - y0, 0.0])  # z: no extent (AMBER: 0 = not periodic)
    park = np.array([0.5 * (x0 + x1), y0 - 4 * float(np.max(rec.radius)), 0.0])
    return origin, lengths, park


def frames_block(pos, vel, omega, park):
    """Spool fields of some frames (x-y, NaN once left) -> the run file's FRAME_VARS."""
    pos, vel, omega = (np.asarray(a, np.float32) for a in (pos, vel, omega))
    here = np.isfinite(pos[..., 0])
    coords = np.zeros(pos.shape[:-1] + (3,), np.float32)
    coords[..., :2] = np.where(here[..., None], pos, np.asarray(park[:2], np.float32))
    vel3 = np.zeros_like(coords)
    vel3[..., :2] = np.where(here[..., None], vel, 0)
    return {"coordinates": coords, "velocities": vel3,
            "angular_velocity": np.where(here, omega, 0).astype(np.float32),
            "present": here.astype(np.int8)}


def _xy(ds, name, flag, k):
    """Frame (or snapshot) k of a 3-component position variable as x-y, NaN where not present."""
    xy = np.array(ds[name][k].values[:, :2], float)  # one frame, also from a lazily opened file
    xy[np.asarray(ds[flag].values[k]) == 0] = np.nan
    return xy


def positions(ds, k):
    """Particle centres (x, y) of frame k, NaN for the particles that have left."""
    return _xy(ds, "coordinates", "present", k)


def velocities(ds, k):
    """Particle velocities (x, y) of frame k, NaN for the particles that have left."""
    return _xy(ds, "velocities", "present", k)


def snapshot_positions(ds, k):
    """Particle centres (x, y) at force snapshot k, NaN for the particles that have left."""
    return _xy(ds, "snapshot_coordinates", "snapshot_present", k)


def wall_lines(ds):
    """The walls there during the discharge as (walls, 2, 2) end points, m."""
    seg = np.asarray(ds.wall_segments.values, float)[np.asarray(ds.wall_present.values) == 1]
    return seg.reshape(-1, 2, 2)


# The arch census (scene.arches): name -> (dims, dtype, units, long name). Ragged per census as
# netCDF's contiguous ragged arrays: arch_size counts each census' members on arch_member.
ARCH_VARS = {
    "arch_time": (("arch",), float, "s", "time of the arch census (a jam, before each release, at a jammed end)"),
    "arch_jam": (("arch",), np.int64, "1", "the jam the census is of (index on the jam dimension)"),
    "arch_kick": (("arch",), np.int64, "1", "the release that followed the census (index on kick; -1: none)"),
    "arch_size": (("arch",), np.int64, "1", "members of the arch over the outlet (0: no spanning chain found)"),
    "arch_span": (("arch",), float, "m", "horizontal distance between the arch's two end contacts with the walls"),
    "arch_max_bond_angle": (("arch",), float, "degree",
                            "largest angle a member forms with its two neighbours (Lozano et al. 2012)"),
    "arch_load": (("arch",), float, "N", "vertical force of the walls on the arch's end members"),
    "arch_member": (("arch_member",), np.int64, "1", "particle index of each member, left to right"),
    "arch_x": (("arch_member",), float, "m", "member centre x at the census"),
    "arch_y": (("arch_member",), float, "m", "member centre y at the census"),
    "arch_radius": (("arch_member",), float, "m", "member radius"),
    "arch_bond_angle": (("arch_member",), float, "degree",
                        "angle of the member with its two neighbours, on the void's side (Lozano et al. 2012)"),
}


def arch_variables(rec) -> dict:
    """The record's arch census as run-file variables, with arch_broken: whether the release
    that followed each census broke its arch (on the arch dimension, so that the kick variables
    stay the flow monitor's own)."""
    from ..scene.arches import members_of, release_broke

    v = {}
    for name, (dims, dtype, units, ln) in ARCH_VARS.items():
        attrs = {"sample_dimension": "arch_member"} if name == "arch_size" else {}
        v[name] = _var(dims, np.asarray(getattr(rec, name, []), dtype), units, ln, **attrs)
    members = members_of(v["arch_size"].values, v["arch_member"].values)
    broke = release_broke(v["arch_kick"].values, v["arch_jam"].values, members, rec.kick_released,
                          len(rec.kick_time))
    kick = v["arch_kick"].values
    per_census = np.array([broke[k] if 0 <= k < broke.size else -1 for k in kick], np.int8)
    v["arch_broken"] = _var(("arch",), per_census, "1",
                            "1 if the release after the census (arch_kick) broke this arch, 0 if it held, "
                            "-1 unknown or no release", flag_values=[-1, 0, 1])
    return v


def to_dataset(rec, frames=True) -> xr.Dataset:
    """The run as a dataset; ``frames=False`` leaves the frames on their spool (see write_run)."""
    if rec.wall_segments is None:
        raise ValueError("the run record has no walls (a record of an older version?)")
    exit_p = np.asarray(rec.exit_particle, np.int64)
    origin, lengths, park = container_box(rec)
    v = {
        "radius": _var(("atom",), rec.radius, "m", "particle radius"),
        "mass": _var(("atom",), rec.mass, "kg", "particle mass"),
        "atom_types": _var(("atom",), size_classes(rec.radius, rec.cfg["particles"]["diameters"]), "1",
                           "size class: 1 + index of the nearest of the scene's particles.diameters"),
        "wall": xr.Variable(("wall",), np.array(rec.wall_names, dtype=object),
                            {"units": "1", "long_name": "wall name"}),
        "wall_segments": _var(("wall", "endpoints"), np.asarray(rec.wall_segments, float), "m",
                              "wall segment from (x0, y0) to (x1, y1): x0, y0, x1, y1"),
        "wall_present": _var(("wall",), np.asarray(rec.wall_present, np.int8), "1",
                             "1 if the wall is there during the discharge (the slide plate is removed at t = 0)",
                             flag_values=[0, 1]),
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
        "kick_impulse": _var(("kick", "xy"), np.asarray(rec.kick_impulse, float).reshape(-1, 2),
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
    v.update(arch_variables(rec))
    coords = []
    if rec.frame_time or rec.snapshots:
        for name, (dims, labels, ln) in LABELS.items():
            if name == "spatial" or rec.frame_time:
                v[name] = xr.Variable(dims[:1], np.array(labels, dtype=object), {"units": "1", "long_name": ln})
                coords.append(name)
    if rec.frame_time:
        count = len(rec.frame_time)
        v["time"] = _var(("frame",), np.asarray(rec.frame_time, float), "s",
                         "time since the plate was removed", standard_name="time")
        coords.append("time")
        v["deep_contacts"] = _var(("frame",), np.asarray(rec.frame_deep_contacts, np.int64), "1",
                                  "contacts deeper than overlap.record of the smaller radius")
        v["cell_origin"] = _var(("frame", "cell_spatial"), np.tile(origin, (count, 1)), "m",
                                "corner of the container box (x, y, z)")
        v["cell_lengths"] = _var(("frame", "cell_spatial"), np.tile(lengths, (count, 1)), "m",
                                 "container box: width, height from the exit strip to the top of the walls, 0 in z")
        v["cell_angles"] = _var(("frame", "cell_angular"), np.full((count, 3), 90.0), "degree",
                                "angles of the container box")
        if frames:
            block = frames_block(rec.frames.array("pos"), rec.frames.array("vel"),
                                 rec.frames.array("omega"), park)
            for name, (dims, field, units, ln) in FRAME_VARS.items():
                v[name] = _var(dims, block[name], units, ln)
    if rec.snapshots:
        sizes = [s[2]["i"].size for s in rec.snapshots]
        cat = {k: np.concatenate([s[2][k] for s in rec.snapshots]) for k in ("i", "j", "fn", "ft", "x", "y")}
        v["snapshot_time"] = _var(("snapshot",), np.array([s[0] for s in rec.snapshots]), "s",
                                  "time of a contact-force snapshot")
        v["snapshot_kind"] = _var(("snapshot",), np.array([FLAG_SNAPSHOT[s[1]] for s in rec.snapshots], np.int8),
                                  "1", "snapshot taken while flowing (0) or at a jam (1)",
                                  flag_values=[0, 1], flag_meanings="flow jam")
        snap = frames_block(np.stack([s[3] for s in rec.snapshots]), np.zeros((len(sizes), rec.radius.size, 2)),
                            np.zeros((len(sizes), rec.radius.size)), park)
        v["snapshot_coordinates"] = _var(("snapshot", "atom", "spatial"), snap["coordinates"], "m",
                                         "particle centres at the snapshot, z = 0 "
                                         "(at parked_position once left, see snapshot_present)")
        v["snapshot_present"] = _var(("snapshot", "atom"), snap["present"], "1",
                                     "1 while the particle is in the hopper at the snapshot, 0 once it has left")
        v["contact_snapshot"] = _var(("contact",), np.repeat(np.arange(len(sizes)), sizes), "1",
                                     "snapshot a contact belongs to")
        v["contact_i"] = _var(("contact",), cat["i"], "1", "first particle of the contact")
        v["contact_j"] = _var(("contact",), cat["j"], "1",
                              "second particle, or -1 - wall index for a wall contact")
        v["contact_fn"] = _var(("contact",), cat["fn"], "N", "normal contact force")
        v["contact_ft"] = _var(("contact",), cat["ft"], "N", "tangential contact force")
        v["contact_x"] = _var(("contact",), cat["x"], "m", "contact point x")
        v["contact_y"] = _var(("contact",), cat["y"], "m", "contact point y")
    ds = xr.Dataset(v).set_coords(coords)
    if rec.frame_time:
        ds.attrs.update(AMBER_ATTRS)  # a trajectory only if it has frames
    ds.attrs.update(provenance())
    ds.attrs.update({
        "title": "hopper_sim discharge run",
        "parked_position": park,
        # The scene as it decides the result, without the keys that never change one
        # (fingerprint.NOT_RESULT_KEYS; threads and checkpoint interval are attributes of their
        # own), keys sorted: one text per scene, however it was given.
        "scene": yaml.safe_dump(result_scene(rec.cfg), sort_keys=True),
        "checkpoint_interval": -1.0 if rec.cfg["output"]["checkpoint_interval"] is None
        else rec.cfg["output"]["checkpoint_interval"],
        "scene_hash": scene_hash(rec.cfg),
        "physics_code": LOADED_PHYSICS_CODE,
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
    labels = {k: ds[k] for k in LABELS if k in ds.variables}
    ds = ds.drop_vars(list(labels))
    enc = {}
    for name, var in ds.variables.items():
        e = dict(COMPRESS) if var.ndim > 0 and var.size > 0 and var.dtype != object else {}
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
        _write_labels(tmp, labels)
        _check_opens(tmp, path, check)
        publish(tmp, path)
    except BaseException as exc:
        full = is_disk_full(exc, path.parent)
        written = Path(tmp).stat().st_size if full and Path(tmp).exists() else 0
        Path(tmp).unlink(missing_ok=True)
        if full:
            before = f"the previous {path.name} is unchanged" if path.exists() else "nothing was written there"
            raise ParameterError(f"{path}: {disk_full(path.parent, 'the run file', written)}; "
                                 f"{before}") from None
        raise


def publish(tmp, path):
    """The last step of an atomic write: the finished temporary file gets the mode a plain
    open() would have given it (mkstemp makes it 0600) and is renamed onto ``path``."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, path)


def _write_labels(tmp, labels):
    """AMBER's label variables as plain char arrays (``char spatial(spatial)``)."""
    import netCDF4

    with netCDF4.Dataset(tmp, "a") as nc:
        for name, (dims, text, ln) in LABELS.items():
            if name not in labels:
                continue
            if dims[0] not in nc.dimensions:
                nc.createDimension(dims[0], len(text))
            width = max(len(t) for t in text)
            if len(dims) > 1 and dims[1] not in nc.dimensions:
                nc.createDimension(dims[1], width)
            var = nc.createVariable(name, "S1", dims)
            var[:] = netCDF4.stringtochar(np.array([t.ljust(width) for t in text], f"S{width}")) if len(dims) > 1 else \
                np.array(text, "S1")
            var.units, var.long_name = "1", ln


def _append_frames(tmp, rec):
    import netCDF4

    n = rec.radius.size
    _, _, park = container_box(rec)
    with netCDF4.Dataset(tmp, "a") as nc:
        if "spatial" not in nc.dimensions:
            nc.createDimension("spatial", 3)
        count = len(rec.frame_time)
        src = {f: rec.frames.array(f) for f in ("pos", "vel", "omega")}
        out = {}
        for name, (dims, field, units, ln) in FRAME_VARS.items():
            shape = (1, n) + ((3,) if "spatial" in dims else ())
            dtype = np.dtype(FRAME_DTYPES[name])
            var = nc.createVariable(name, dtype, dims, fill_value=False, chunksizes=shape, **COMPRESS)
            var.units, var.long_name = units, ln
            var.coordinates = "time"
            out[name] = var
        for lo in range(0, count, FRAME_BLOCK):
            block = frames_block(*(src[f][lo:lo + FRAME_BLOCK] for f in ("pos", "vel", "omega")), park)
            for name, var in out.items():
                var[lo:lo + FRAME_BLOCK] = block[name]


def _check_opens(tmp, path, check):
    """Reopen what was written (its scalars and the last frame): a broken write fails here, and
    so does a last frame that is not finite."""
    with xr.open_dataset(tmp, engine="netcdf4", decode_timedelta=False) as ds:
        small = ds[[k for k in ds.variables if k not in FRAME_VARS]].load()
        small.attrs.update(ds.attrs)
        if "coordinates" in ds:
            last = ds.coordinates[-1].values
            if not np.all(np.isfinite(last)):
                raise ValueError(f"{path}: the last frame's coordinates are not all finite")
        if check is not None:
            check(small, path)


def read_run(path) -> xr.Dataset:
    """The run file, loaded; with frames, ``time`` indexes them (``ds.sel(time=t, method="nearest")``)."""
    with xr.open_dataset(path, engine="netcdf4", decode_timedelta=False) as ds:
        ds = ds.load()
    if "time" in ds.coords and ds["time"].dims == ("frame",):
        ds = ds.set_xindex("time")
    return ds


def scene_of(ds) -> dict:
    return yaml.safe_load(ds.attrs["scene"])
