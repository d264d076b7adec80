"""Throughput benchmark: a settled dense bed of the thesis' binary mixture in a closed box."""

from __future__ import annotations

import math
import time

import numba
import numpy as np

from .collide import calibrated
from .engine.simulation import ContactModel, Engine
from .errors import ParameterError
from .scene.fill import draw_radii, place_in_rows, settle
from .scene.geometry import box_walls
from .thesis import DIAMETERS_M as THESIS_DIAMETERS, NUMBER_FRACTIONS as THESIS_FRACTIONS, \
    PARTICLES as THESIS_PARTICLES, WIDTH_M

# The box is 0.43 m x sqrt(n / 8750) wide: below this many particles it cannot hold two of the
# largest beads side by side (one bead in a narrower box overlaps both walls and blows up).
MIN_PARTICLES = math.ceil(THESIS_PARTICLES * (2 * max(THESIS_DIAMETERS) / WIDTH_M) ** 2)
# The bed's time step, s. At rest it costs the same at any step (0.996 at 5.02e-5 s against this,
# docs/performance.md); a flow's cost per step does depend on it.
BED_DT = 2e-5


def bed(n, model="plastic", friction=0.5, dt=BED_DT, threads=None, seed=0, settle_time=3.0):
    """A box of the thesis' aspect (43 cm wide for 8750 particles), filled and settled."""
    rng = np.random.default_rng(seed)
    radii = draw_radii(n, THESIS_DIAMETERS, THESIS_FRACTIONS, rng)
    width = WIDTH_M * math.sqrt(n / THESIS_PARTICLES)
    contact = calibrated(ContactModel(model=model, friction=friction, wall_friction=friction), 0.7, 0.5)
    pos, top = place_in_rows(radii, 0.0, width, 0.0, 0.0005, rng)
    eng = Engine(pos, radii, contact, walls=box_walls(width, top + 0.1), dt=dt, threads=threads,
                 skin=0.001)
    if settle_time:
        settle(eng, settle_time, ke_per_particle=1e-9, check_every=0.01)
    return eng


def same_bed(eng, model, friction, threads):
    """A new engine on another's positions and walls, with another law and thread count."""
    contact = calibrated(ContactModel(model=model, friction=friction, wall_friction=friction), 0.7, 0.5)
    a = eng.alive
    return Engine(eng.pos[a], eng.radius[a], contact, walls=eng.walls, dt=eng.dt, threads=threads,
                  skin=eng.skin)


def time_steps(eng, steps):
    """Particle-steps per second of ``steps`` steps (after a few to warm up)."""
    eng.run(10)
    t0 = time.perf_counter()
    eng.run(steps)
    wall = time.perf_counter() - t0
    return eng.alive.size * steps / wall, wall


def _check_int(name, value, lo, hi=None, why=""):
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
    if not ok or value < lo or (hi is not None and value > hi):
        upto = f" to {hi}" if hi is not None else " or more"
        raise ParameterError(f"{name} = {value!r} is out of range: allowed an integer, {lo}{upto}{why}")
    return int(value)


def check_arguments(particles, steps, threads):
    """The benchmark's sizes, refused before anything is built (threads: None = numba's count)."""
    _check_int("particles", particles, MIN_PARTICLES, why=" (the box must hold two of the largest beads side by side)")
    _check_int("steps", steps, 1)
    if threads is not None:
        top = numba.config.NUMBA_NUM_THREADS
        _check_int("threads", threads, 1, top, why=" on this machine (numba.config.NUMBA_NUM_THREADS)")


def run_bench(particles=8750, steps=2000, threads=None, dt=BED_DT, model="plastic", friction=0.5,
              settle_time=3.0):
    check_arguments(particles, steps, threads)
    threads = numba.get_num_threads() if threads is None else int(threads)
    eng = bed(particles, model, friction, dt, threads, settle_time=settle_time)
    rate, wall = time_steps(eng, steps)
    return {
        "particle_steps_per_s": rate,
        "particles": particles,
        "steps": steps,
        "threads": threads,
        "dt": eng.dt,
        "model": model,
        "friction": friction,
        "wall_time_s": wall,
        "wall_time_per_simulated_s": wall / (steps * eng.dt),
        "rebuilds": eng.rebuilds,
        "max_overlap_ratio": eng.max_overlap_seen,
    }
