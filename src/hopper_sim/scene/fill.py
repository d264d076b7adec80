"""Deterministic, overlap-free placement of a particle population, then settling under gravity."""

from __future__ import annotations

import math

import numpy as np

from ..errors import SimulationError


class FillError(SimulationError):
    """The fill did not come to rest in the allowed time."""


class FillStopped(Exception):
    """The placement or the settling stopped at a check because ``stop()`` asked it to (a
    signal: ``discharge.stop_on_signals``); the engine is as the last check left it."""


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


def inner_half_width(y, width, angle_deg, opening):
    """Half the free width at height y above the outlet (inside the inclined walls)."""
    if angle_deg == 0.0:
        return width / 2
    return min(width / 2, opening / 2 + y / math.tan(math.radians(angle_deg)))


def row_half_width(y, width, angle_deg, opening, d_max, gap):
    """Half the width a row of the fill at height y may use (``build.place``): inside the side
    walls, and inside the inclined walls by the clearance a sphere of diameter d_max needs
    from them, r / sin(theta), less the gap."""
    clear = 0.5 * d_max / math.sin(math.radians(angle_deg)) if angle_deg > 0 else 0.5 * d_max
    return min(inner_half_width(y, width, angle_deg, opening) - clear + 0.5 * d_max, width / 2) - gap


def fits_a_row(half, diameter, gap) -> bool:
    """Whether a particle of that diameter fits a row of that half width (``build.place``)."""
    return -half + diameter + gap <= half


def smallest_fill_angle(width, d_max, gap) -> float:
    """The smallest hopper angle (deg, from the horizontal) above 0 at which ``build.place``
    can put a particle of diameter d_max in a row: high in the container a row spans the width
    less the clearance d_max / (2 sin(theta)) from each inclined wall, so that
    sin(theta) >= d_max / (width - 3 gap). A flat bottom (0) needs d_max <= width - 3 gap, the
    same as 90 deg; nan where no angle does."""
    room = width - 3 * gap
    if not room > 0 or d_max > room:
        return math.nan
    return math.degrees(math.asin(d_max / room))


def fill_angle_message(cfg, d_max, smallest) -> str:
    """The refusal of a fill that cannot be placed: a particle of diameter d_max fits no row."""
    w, th, gap = cfg["container"]["width"], cfg["hopper"]["angle"], cfg["fill"]["gap"]
    room = w - 3 * gap
    if math.isnan(smallest):
        return (f"particles.diameters = {cfg['particles']['diameters']!r}: the fill cannot be "
                f"placed, its largest particle ({d_max:.4g} m with particles.spread) fits no row of "
                f"container.width = {w} m less 3 fill.gap; allowed: diameters up to {room:.4g} m "
                f"with their spread, or a wider container")
    return (f"hopper.angle = {th!r}: the fill cannot be placed, a particle of {d_max:.4g} m keeps "
            f"d / (2 sin(angle)) from each inclined wall and fits a row of container.width = {w} m "
            f"(less 3 fill.gap) only from {smallest:.4g} deg; allowed: 0 (a flat bottom) or "
            f"{smallest:.4g} to 80 deg")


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


SETTLE_CHECK = 0.01  # s of simulated time between two checks of the settling


def settle(engine, max_time, ke_per_particle, check_every=SETTLE_CHECK, drag=20.0, relax=0.02,
           progress=None, stop=None, start=None):
    """Settle under gravity until the mean kinetic energy per particle is below
    ``ke_per_particle`` (J), then let the bed relax for ``relax`` s without drag.

    The loose placement (area fraction ~0.6) compacts to ~0.82; left to free fall, its top
    would hit the bed at metres per second. A background drag (terminal speed g/drag) keeps the
    compaction gentle, and the criterion is checked under it: without friction nothing else
    damps the small elastic vibrations of a bed (below yield the plastic law is elastic too).
    Returns the settling time; raises if not settled within ``max_time``. Before each check's
    steps, ``stop()`` (if given) may ask it to stop: FillStopped, with the drag off and the
    engine as the last check left it; a settle called again with ``start`` (the engine time the
    first began at) goes on bit-identically.
    """
    steps = max(1, int(round(check_every / engine.dt)))
    t0 = engine.t if start is None else start
    ke = np.inf
    try:
        engine.set_drag(drag)
        while engine.t - t0 < max_time:
            if stop is not None and stop():
                raise FillStopped()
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
