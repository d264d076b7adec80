"""One row per run, and the flow intervals of every run, from the netCDF files."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..io.netcdf import scene_of
from ..io.run_checks import RunFileError
from ..io.run_reader import iter_runs
from .flux import THESIS_TOTAL_MASS_G, steady_area_rate, steady_mass_rate, whole_discharge_area_flux
from .release_study import release_label
from ..thesis import JAM_CLASSES, PARTICLES as THESIS_PARTICLES


def jam_class(n):
    """The thesis' colour for the number of jams in a run (figures 4-8)."""
    for lo, hi, colour in JAM_CLASSES:
        if n >= lo and (hi is None or n <= hi):
            return colour
    raise ValueError(n)


def _scalar(ds, name):
    return float(ds[name]) if name in ds else np.nan


def run_row(ds) -> dict:
    cfg = scene_of(ds)
    n = ds.sizes["atom"]
    empty = float(ds.empty_time)
    discharged = int(ds.discharged_particles)
    return {
        "angle": float(cfg["hopper"]["angle"]),
        "opening": float(cfg["hopper"]["opening"]),
        "model": cfg["material"]["model"],
        "seed": int(cfg["seed"]),
        "particles": n,
        "status": ds.attrs["status"],
        "emptied": bool(int(ds.emptied)),
        "empty_time": empty,
        "end_time": float(ds.end_time),
        "n_jams": int(ds.n_jams),
        "n_kicks": int(ds.n_kicks),
        "release": release_label(cfg),
        # the most kinetic energy one kick or tap added, over M g d of the bed left
        "release_energy_max": float(ds.kick_energy_fraction.max())
        if "kick_energy_fraction" in ds and ds.kick_energy_fraction.size else 0.0,
        "jam_class": jam_class(int(ds.n_jams)),
        "residual": int(ds.residual_particles),
        "mass_discharged": float(ds.mass_discharged),
        "steady_mass_rate": steady_mass_rate(ds),
        "steady_area_rate": steady_area_rate(ds),
        # the experiment's flux as cross-section: all of it over the empty time, jam stops included
        "whole_area_rate": whole_discharge_area_flux(ds, jams=True),
        # the same without the stops between each jam and the tap that freed it: their length is
        # the release rule's, not the flow's
        "flowing_area_rate": whole_discharge_area_flux(ds),
        # The thesis' flux: its fill mass over the empty time, per particle discharged here.
        "thesis_flux": discharged * THESIS_TOTAL_MASS_G / THESIS_PARTICLES / empty
        if np.isfinite(empty) and empty > 0 else np.nan,
        "fill_time": float(ds.fill_time),
        "dt": float(ds.attrs["dt"]),
        "damping": float(ds.attrs["damping"]),
        "yield_force": float(ds.attrs["yield_force"]) if float(ds.attrs["yield_force"]) > 0 else np.nan,
        "steps": int(ds.attrs["steps"]),
        "threads": int(ds.attrs["threads"]),
        "wall_time": float(ds.wall_time),
        "particle_steps_per_second": float(ds.particle_steps_per_second),
        "max_overlap_ratio": float(ds.max_overlap_ratio),
        # where the contact law was pushed furthest (NaN for files written before these existed)
        "max_overlap_time": _scalar(ds, "max_overlap_time"),
        "max_overlap_x": _scalar(ds, "max_overlap_x"),
        "max_overlap_y": _scalar(ds, "max_overlap_y"),
        "deep_contacts_max": _scalar(ds, "deep_contacts_max"),
        "max_contact_force": float(ds.contact_fn.max()) if "contact_fn" in ds and ds.contact_fn.size else np.nan,
        "scene_hash": ds.attrs.get("scene_hash", ""),
        "mean_diameter": float(2 * ds.radius.mean()),
    }


def flow_intervals(ds, path=None) -> pd.DataFrame:
    """Each flow interval: from a restart to the next jam (observed), or to the end (censored),
    with ``particles``, the avalanche: the exits after its start up to its end.

    A run that ends emptied, or at its maximum time, ends its last interval censored; one that
    ends in a permanent jam has no censored interval after that jam. A jam is timed at its last
    exit and a restart at the kick or tap after which particles left, so every exit of a run belongs to
    one avalanche, with one exception: a flat-bottomed run's trickle after its end of flow. The
    censored avalanche of a sloped run that emptied also counts the particles still falling below
    the outlet after the empty time (the top-most one passed the outlet then). A run that passed
    ``io.run_checks.check_run`` has no negative interval; as a last guard one is refused
    (RunFileError naming ``path``, by default the file the dataset was read from).
    """
    jams = np.asarray(ds.jam_time.values, float)
    restarts = np.asarray(ds.restart_time.values, float)
    rows = [(restarts[k], jams[k], True) for k in range(min(jams.size, restarts.size))]
    if ds.attrs["status"] in ("emptied", "max_time") and restarts.size > jams.size:
        end = float(ds.empty_time) if ds.attrs["status"] == "emptied" else float(ds.end_time)
        rows.append((restarts[-1], end, False))
    df = pd.DataFrame(rows, columns=["start", "end", "observed"])
    df["duration"] = df["end"] - df["start"]
    exits = np.sort(np.asarray(ds.exit_time.values, float))
    sloped_empty = ds.attrs["status"] == "emptied" and float(scene_of(ds)["hopper"]["angle"]) > 0
    upto = np.where(df["observed"] | (not sloped_empty), df["end"], np.inf)
    df["particles"] = (np.searchsorted(exits, upto, side="right")
                       - np.searchsorted(exits, df["start"].to_numpy(), side="right")).astype(int)
    bad = df.index[~(df["duration"] >= 0)]
    if len(bad):
        r = df.loc[bad[0]]
        name = path if path is not None else ds.encoding.get("source", "the run")
        raise RunFileError(f"{name}: flow interval {int(bad[0])} from {r['start']:.6g} s to "
                           f"{r['end']:.6g} s has a negative or undefined duration "
                           f"({r['duration']:.6g} s); the run file is inconsistent")
    return df


def tables(paths, remake=None, scenes=None):
    """(runs, intervals) data frames for a set of run files.

    Each file is read by ``io.run_reader.iter_runs``: one that does not open, is not a complete,
    consistent record, or is a run given twice, is refused with one line naming it
    (RunFileError); so is one whose embedded scene is not ``scenes[path]`` (the scene the
    campaign asks for), naming the first key that differs. ``remake(path)``, if given, is the
    command that remakes a file."""
    runs, intervals = [], []
    for p, ds in iter_runs(paths, remake, scenes):
        row = run_row(ds)
        runs.append(row)
        iv = flow_intervals(ds, p)
        for k in ("angle", "opening", "model", "seed"):
            iv[k] = row[k]
        intervals.append(iv)
    runs = pd.DataFrame(runs).sort_values(["model", "angle", "opening", "seed"], ignore_index=True)
    intervals = pd.concat(intervals, ignore_index=True) if intervals else pd.DataFrame()
    return runs, intervals
