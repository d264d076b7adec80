"""What the benchmarks share: the flowing hopper state, LAMMPS' inputs, best-of-blocks timing,
the perfectly parallel loop, and the tiny case every benchmark's ``--smoke`` runs.

Not a benchmark: the scripts beside it import it (``python benchmarks/NAME.py`` puts this folder
on the path). LAMMPS' reference inputs are the files in ``benchmarks/lammps/``:
``params.lmp`` (the contact law and materials), ``in.hopper_prism`` (fill and discharge with
prism walls) and ``in.hopper_bench`` (the timed flowing run).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit, prange

from hopper_sim.fingerprint import result_scene
from hopper_sim.scene.config import resolve
from hopper_sim.scene.discharge import Discharge

LAMMPS_INPUTS = Path(__file__).resolve().parent / "lammps"
LMP_ENV = {"OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"}

# A benchmark's --smoke: its code paths on a scene small enough to run in seconds. The figures it
# prints then say nothing about speed; the smoke tests (tests/test_benchmarks.py) check only that
# they are there, positive and finite.
SMOKE_SCENE = ["container.width=0.1", "container.height=0.25", "particles.count=200"]
SMOKE_HELP = "a tiny case, seconds long: checks that the benchmark runs; its figures mean nothing"

# The flowing hopper: the thesis case 60 deg, 4.5 cm, without frames.
FLOWING_SCENE = ["hopper.angle=60", "hopper.opening=0.045", "output.frames_per_second=0"]


def scene_cfg(model, extra=()):
    """The flowing hopper's resolved scene with ``model`` as its normal law, and overrides."""
    return resolve({}, FLOWING_SCENE + [f"material.model={model}"] + list(extra))


def cache_path(workdir, cfg, t_open):
    """Where the flowing state of ``cfg`` at ``t_open`` s after the plate went is cached."""
    # the state's identity: the scene as it decides the result (not the skin, the threads)
    key = hashlib.sha256(json.dumps(result_scene(cfg), sort_keys=True, default=str).encode()).hexdigest()[:12]
    return Path(workdir) / f"flowing_{key}_t{t_open:g}.npz"


def remove_below(eng, y):
    """Remove the alive particles below height ``y`` (those that have left), as a run does."""
    a = eng.alive
    gone = a[eng.pos[a, 1] < y]
    if gone.size:
        eng.remove(gone)


def make_state(cfg, t_open, path):
    """Fill, open, discharge to t_open after the plate went; cache the alive particles."""
    t0 = time.perf_counter()
    d = Discharge(cfg, progress=False)
    eng = d.eng
    chunk = max(1, int(round(cfg["time"]["check_interval"] / eng.dt)))  # 40 at the scene's dt
    y_exit = -cfg["empty"]["exit_margin"]
    left = int(round(t_open / eng.dt))
    while left > 0:
        k = min(chunk, left)
        eng.run(k)
        left -= k
        remove_below(eng, y_exit)
    a = eng.alive
    state = dict(index=eng.ids[a], pos=eng.pos[a], vel=eng.vel[a], omega=eng.omega[a], radius=eng.radius[a],
                 mass=eng.mass[a], n_fill=eng.n, t_since_open=eng.t - d.t_start, dt_scene=eng.dt,
                 fill_time=d.t_start, cfg=json.dumps(cfg, sort_keys=True, default=str),
                 wall_s=time.perf_counter() - t0)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part.npz")
    np.savez(tmp, **state)
    tmp.replace(path)
    return path


def load_state(path):
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def bed_arguments(description, particles, steps):
    """The arguments of a benchmark on the settled bench bed (``--particles``, ``--steps``,
    ``--blocks``, ``--threads``, ``--smoke``), parsed, the tiny case applied."""
    p = argparse.ArgumentParser(description=description,
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--particles", type=int, default=particles)
    p.add_argument("--steps", type=int, default=steps)
    p.add_argument("--blocks", type=int, default=3)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--smoke", action="store_true", help=SMOKE_HELP + " (200 particles, 20 steps, 1 block)")
    args = p.parse_args()
    if args.smoke:
        args.particles, args.steps, args.blocks = 200, 20, 1
    return args


def bed_engine(bed, threads, contact=None, **engine):
    """An engine on the settled particles of the bench bed ``bed`` (its walls, step and skin),
    with ``contact`` in place of the bed's laws if given and other Engine arguments."""
    from hopper_sim.engine.simulation import Engine

    a = bed.alive
    return Engine(bed.pos[a], bed.radius[a], contact or bed.contact, walls=bed.walls, dt=bed.dt,
                  threads=threads, skin=bed.skin, **engine)


def best_rate(eng, steps, blocks):
    """(particle-steps per CPU second, per wall second) of the best of ``blocks`` timed blocks
    of ``steps``, after ``steps`` untimed ones (compiled, and past the first steps' transient).
    On one thread the process's CPU time is less noisy than the wall clock on a shared machine."""
    eng.run(steps)
    cpu = wall = float("inf")
    for _ in range(blocks):
        c0, t0 = time.process_time(), time.perf_counter()
        eng.run(steps)
        cpu = min(cpu, time.process_time() - c0)
        wall = min(wall, time.perf_counter() - t0)
    return steps * eng.alive.size / cpu, steps * eng.alive.size / wall


# The perfectly parallel loop: what two threads can give at all in this phase of the machine.
@njit(cache=True)
def _multiply_add(a, reps):
    s0 = s1 = s2 = s3 = 0.0
    for _ in range(reps):
        for i in range(0, a.size, 4):
            s0 += a[i] * 1.0001
            s1 += a[i + 1] * 0.9999
            s2 += a[i + 2] * 1.0001
            s3 += a[i + 3] * 0.9999
    return s0 + s1 + s2 + s3


@njit(cache=True, parallel=True)
def _each_thread(a, reps, threads, out):
    """The multiply-add loop on each of ``threads`` threads, each on its own row of ``a``."""
    for w in prange(threads):
        out[w] = _multiply_add(a[w], reps)


def perfectly_parallel(pairs, reps=2000, seconds=1.0):
    """An L1-resident multiply-add loop, the same on each thread and nothing shared: work per
    second for ``seconds`` on one thread, then on two, ``pairs`` times; returns each pair's
    two-thread over one-thread work (2.00 on two dedicated cores)."""
    a = np.random.default_rng(0).random((2, 4096))
    out = np.zeros(2)
    rate = {}
    ratios = []
    for threads in (1, 2):
        numba.set_num_threads(threads)
        _each_thread(a, 10, threads, out)
    for _ in range(pairs):
        for threads in (1, 2):
            numba.set_num_threads(threads)
            calls, t0 = 0, time.perf_counter()
            while time.perf_counter() - t0 < seconds:
                _each_thread(a, reps, threads, out)
                calls += 1
            rate[threads] = calls * threads / (time.perf_counter() - t0)
        ratios.append(rate[2] / rate[1])
    return np.array(ratios)
