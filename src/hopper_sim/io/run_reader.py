"""The one way a command or rule reads run files: opened, brought up to the current format or
refused by name, checked, and each run given once.

``read_checked(path)`` is ``run_checks.open_run``, then ``run_checks.check_run`` (and, given the
scene the campaign asks for, ``check_scene_matches``), then the variables that later versions
added and that follow from what an older file holds (``exit_mass``, ``exit_radius``,
``mass_discharged``: the mass and radius of each particle that left) are filled in; a file
without a variable its readers need that cannot be derived is refused by name, with the command
that remakes it. ``iter_runs(paths)`` and ``read_runs`` read each and refuse a run given twice: the same file
(one path twice, a link) or the same record (its embedded scene and exits, in a copy).

Every refusal is one ``RunFileError`` line naming the file.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
import xarray as xr

from .run_checks import RunFileError, check_run, check_scene_matches, default_remake, open_run

# What the readers (analysis.tables.run_row, the CLI) take from a run file beyond what
# run_checks.check_run requires, and which no older file's content gives back.
READER_VARIABLES = ("fill_time", "wall_time", "particle_steps_per_second", "max_overlap_ratio")
READER_ATTRS = ("damping", "yield_force", "threads")


def _upgrade(ds: xr.Dataset, path, remake) -> xr.Dataset:
    """The dataset with what an older format lacks and its content gives (exit_mass,
    exit_radius, mass_discharged); RunFileError for anything else a reader needs."""
    who = np.asarray(ds.exit_particle.values, np.int64)
    derived = {"exit_mass": ("mass", "kg", "mass of the particle that left"),
               "exit_radius": ("radius", "m", "radius of the particle that left")}
    for name, (of, units, long_name) in derived.items():
        if name not in ds.variables:
            ds[name] = xr.Variable(("exit",), np.asarray(ds[of].values, float)[who],
                                   {"units": units, "long_name": long_name})
    if "mass_discharged" not in ds.variables:
        ds["mass_discharged"] = xr.Variable((), float(np.sum(ds.exit_mass.values)),
                                            {"units": "kg", "long_name": "mass that left the hopper"})
    missing = [v for v in READER_VARIABLES if v not in ds.variables] + \
              [f"attribute {a}" for a in READER_ATTRS if a not in ds.attrs]
    if missing:
        raise RunFileError(f"{path}: a run file of an older format, without {', '.join(missing)}; "
                           f"remake it with: {remake}")
    return ds


def read_checked(path, remake=None, scene=None) -> xr.Dataset:
    """A run file opened, checked (against ``scene``, the resolved scene it must have been made
    from, if given) and in the current format; one RunFileError line naming it if it is not.
    ``remake``: the command that remakes it (default: ``run_checks.default_remake``)."""
    cmd = remake if remake is not None else default_remake(path)
    ds = open_run(path, remake=cmd)
    check_run(ds, path, remake=cmd)
    if scene is not None:
        check_scene_matches(ds, scene, path, remake=cmd)
    return _upgrade(ds, path, cmd)


def record_hash(ds: xr.Dataset) -> str:
    """What makes a run this run: its embedded scene and its exits (times and particles)."""
    h = hashlib.sha256(str(ds.attrs["scene"]).encode())
    for name in ("exit_time", "exit_particle"):
        h.update(np.ascontiguousarray(ds[name].values).tobytes())
    return h.hexdigest()


def _file_id(path):
    try:
        st = os.stat(path)
        return st.st_dev, st.st_ino
    except OSError:
        return str(Path(path).resolve())


def iter_runs(paths, remake=None, scenes=None):
    """(path, dataset) of every run file, read with ``read_checked`` one at a time, in order; a
    run given twice (the same file, or a copy with the same record: ``record_hash``) is refused,
    naming both. ``remake(path)``, if given, is the command that remakes a file;
    ``scenes[str(path)]`` the scene it must have been made from."""
    files, records = {}, {}
    for p in paths:
        fid = _file_id(p)
        if fid in files:
            raise RunFileError(f"{p}: the same file as {files[fid]}, given twice; each run may be "
                               f"given once (a second copy is not a second seed)")
        files[fid] = p
        ds = read_checked(p, remake(p) if remake is not None else None,
                          scenes[str(p)] if scenes is not None else None)
        key = record_hash(ds)
        if key in records:
            raise RunFileError(f"{p}: the same run as {records[key]} (the same scene and exits), "
                               f"given twice; each run may be given once (a copy is not a second seed)")
        records[key] = p
        yield p, ds


def read_runs(paths, remake=None, scenes=None) -> list[xr.Dataset]:
    """The datasets of ``iter_runs``, all read before any is used."""
    return [ds for _, ds in iter_runs(paths, remake, scenes)]
