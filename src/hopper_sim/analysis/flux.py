"""Discharge rates: the thesis' flux (1024.65 g / empty time), the measured steady rate, and
the rate over successive parts of the discharge.

The steady rate counts what left between 20 % and 80 % of the discharged amount, over the time
the hopper was actually flowing in that window (the stops between a jam and the kick that
released it are taken out), so jams do not bias it. The parts' rates keep the stops, as the
experiment's flux does: they show where a whole discharge is slower than its steady part (a
shallow hopper's last tenth, the layer left on its walls).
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


def check_fractions(fractions):
    """The cuts of ``part_rates`` as an array; ValueError unless strictly increasing inside (0, 1)."""
    f = np.asarray(fractions, float)
    if f.ndim != 1 or f.size == 0 or not (np.all(f > 0.0) and np.all(f < 1.0) and np.all(np.diff(f) > 0.0)):
        raise ValueError(f"fractions = {[float(x) for x in np.atleast_1d(fractions)]}: allowed a strictly increasing "
                         f"list of numbers between 0 and 1 (exclusive)")
    return f


def part_rates(times, amounts, end_time, fractions=(0.1, 0.5, 0.9)):
    """The discharge cut at ``fractions`` of the total amount (strictly increasing, inside
    (0, 1)): one (first fraction, last fraction, seconds, amount per second) per part, from
    t = 0 to the exit that completes the first fraction, ..., from the last one to ``end_time``
    (the empty time: the parts' seconds add up to it, so the amount over it is the whole
    discharge's flux). Times are the simulated clock, stops at jams included."""
    f = check_fractions(fractions)
    times = np.asarray(times, float)
    if times.size == 0:
        raise ValueError("no particle left: there is no discharge to cut into parts")
    order = np.argsort(times, kind="stable")
    t, cum = times[order], np.cumsum(np.asarray(amounts, float)[order])
    cuts = t[np.minimum(np.searchsorted(cum, f * cum[-1]), cum.size - 1)]
    edges = np.concatenate([[0.0], f, [1.0]])
    bounds = np.concatenate([[0.0], cuts, [float(end_time)]])  # the parts add up to end_time
    return [(float(a), float(b), float(t1 - t0), float((b - a) * cum[-1] / (t1 - t0)) if t1 > t0 else float("nan"))
            for a, b, t0, t1 in zip(edges[:-1], edges[1:], bounds[:-1], bounds[1:])]


def part_mass_rates(ds, fractions=(0.1, 0.5, 0.9)):
    """``part_rates`` of a run's discharged mass in g/s, to its empty time (a run that did not
    empty: to its end)."""
    end = float(ds.empty_time) if bool(ds.emptied) else float(ds.end_time)
    return [(a, b, sec, rate * 1e3) for a, b, sec, rate in
            part_rates(ds.exit_time.values, ds.exit_mass.values, end, fractions)]


def thesis_flux(empty_time_s):
    """The thesis' flux in g/s: 1024.65 g over the empty time."""
    return THESIS_TOTAL_MASS_G / np.asarray(empty_time_s, float)
