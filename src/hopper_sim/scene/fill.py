"""Deterministic, overlap-free placement of a particle population, then settling under gravity."""

from __future__ import annotations

import numpy as np

from ..errors import SimulationError


class FillError(SimulationError):
    """The fill did not come to rest in the allowed time."""


def draw_radii(n, diameters, fractions, rng):
    """n radii drawn with the given number fractions, shuffled deterministically by ``rng``.

    Counts are rounded so that they sum to n exactly (largest remainders first)."""
    fractions = np.asarray(fractions, float)
    exact = fractions / fractions.sum() * n
    counts = np.floor(exact).astype(int)
    order = np.argsort(-(exact - counts), kind="stable")
    counts[order[: n - counts.sum()]] += 1
    radii = np.repeat(np.asarray(diameters, float) / 2, counts)
    rng.shuffle(radii)
    return radii


def place_in_rows(radii, x_left, x_right, y_bottom, gap, rng):
    """Fill rows left to right, bottom to top, with a random gap jitter; never overlapping.

    Each row is as tall as the largest diameter, so rows cannot overlap; within a row particles
    sit on the row's bottom line plus a jitter. Returns positions and the top of the last row.
    """
    n = radii.size
    pos = np.empty((n, 2))
    d_max = 2 * radii.max()
    row_h = d_max + gap
    x = x_left
    y = y_bottom
    for k in range(n):
        r = radii[k]
        if x + 2 * r + gap > x_right:
            x = x_left
            y += row_h
        jitter = rng.uniform(0.0, gap)
        pos[k, 0] = x + gap + r + 0.5 * jitter
        pos[k, 1] = y + gap + r + rng.uniform(0.0, d_max - 2 * r + 0.5 * gap)
        x = pos[k, 0] + r + 0.5 * jitter
    return pos, y + row_h


def settle(engine, max_time, ke_per_particle, check_every=0.01, drag=20.0, relax=0.02,
           progress=None):
    """Settle under gravity until the mean kinetic energy per particle is below
    ``ke_per_particle`` (J), then let the bed relax for ``relax`` s without drag.

    The loose placement (area fraction ~0.6) compacts to ~0.82; left to free fall, its top
    would hit the bed at metres per second. A background drag (terminal speed g/drag) keeps the
    compaction gentle, and the criterion is checked under it: without friction nothing else
    damps the small elastic vibrations of a bed (below yield the plastic law is elastic too).
    Returns the settling time; raises if not settled within ``max_time``.
    """
    steps = max(1, int(round(check_every / engine.dt)))
    t0 = engine.t
    ke = np.inf
    try:
        engine.set_drag(drag)
        while engine.t - t0 < max_time:
            engine.run(steps)
            ke = engine.kinetic_energy() / max(engine.alive.size, 1)
            if progress is not None:
                progress(engine.t - t0, ke)
            if ke < ke_per_particle:
                engine.set_drag(0.0)
                engine.run(max(1, int(round(relax / engine.dt))))
                return engine.t - t0
    finally:
        engine.set_drag(0.0)
    raise FillError(f"the fill did not settle within {max_time} s (mean kinetic energy {ke:.3g} J per "
                    f"particle, criterion {ke_per_particle:.3g} J); allowed: raise fill.max_time or "
                    f"fill.kinetic_energy, or check the time step (dt = {engine.dt:.3g} s)")
