"""Discharge rates: the thesis' flux (1024.65 g / empty time) and the measured steady rate.

The steady rate counts what left between 20 % and 80 % of the discharged amount, over the time
the hopper was actually flowing in that window (the stops between a jam and the kick that
released it are taken out), so jams do not bias it.
"""

from __future__ import annotations

import numpy as np

from ..thesis import TOTAL_MASS_G as THESIS_TOTAL_MASS_G

WINDOW = (0.2, 0.8)


def downtime_intervals(jam_time, restart_time):
    """[jam, next restart] for each jam that flow recovered from."""
    jam_time = np.asarray(jam_time, float)
    restarts = np.asarray(restart_time, float)[1:]
    k = min(jam_time.size, restarts.size)
    return np.stack([jam_time[:k], restarts[:k]], axis=1) if k else np.zeros((0, 2))


def flowing_time(t, downtime):
    """Flowing time elapsed up to each t: t minus the downtime before it."""
    t = np.asarray(t, float)
    lost = np.zeros_like(t)
    for a, b in downtime:
        lost += np.clip(t - a, 0.0, b - a)
    return t - lost


def steady_window(times, amounts, window=WINDOW):
    """The exits at the window's fractions of the total: (times, cumulative amounts) at both ends."""
    times = np.asarray(times, float)
    amounts = np.asarray(amounts, float)
    order = np.argsort(times, kind="stable")
    t, cum = times[order], np.cumsum(amounts[order])
    lo, hi = np.minimum(np.searchsorted(cum, np.multiply(window, cum[-1])), cum.size - 1)
    return t[[lo, hi]], cum[[lo, hi]]


def steady_rate(times, amounts, jam_time=(), restart_time=(0.0,), window=WINDOW, min_exits=20):
    """Amount per flowing second between the window's fractions of the total (NaN if too few)."""
    if np.size(times) < min_exits:
        return float("nan")
    t, cum = steady_window(times, amounts, window)
    tau = flowing_time(t, downtime_intervals(jam_time, restart_time))
    if tau[1] <= tau[0]:
        return float("nan")
    return float((cum[1] - cum[0]) / (tau[1] - tau[0]))


def steady_mass_rate(ds):
    """kg/s from a run's dataset."""
    return steady_rate(ds.exit_time.values, ds.exit_mass.values, ds.jam_time.values,
                       ds.restart_time.values)


def steady_area_rate(ds):
    """m^2/s of particle cross-section: the 2D volumetric rate V of Beverloo's law."""
    return steady_rate(ds.exit_time.values, np.pi * ds.exit_radius.values ** 2,
                       ds.jam_time.values, ds.restart_time.values)


def whole_discharge_area_flux(ds, jams=False) -> float:
    """m^2/s: the cross-section of every particle that left over the time the discharge took, the
    experiment's definition of the flux (fill / empty time) when ``jams``; otherwise over that time
    less the stops between each jam and the tap that released it, as the steady rate counts it.
    NaN for a run that did not empty."""
    if not bool(ds.emptied):
        return float("nan")
    duration = float(ds.empty_time)
    if not jams:
        stops = downtime_intervals(ds.jam_time.values, ds.restart_time.values)
        duration -= float(np.sum(stops[:, 1] - stops[:, 0])) if len(stops) else 0.0
    return float(np.sum(np.pi * ds.exit_radius.values ** 2) / duration)


def thesis_flux(empty_time_s):
    """The thesis' flux in g/s: 1024.65 g over the empty time."""
    return THESIS_TOTAL_MASS_G / np.asarray(empty_time_s, float)
