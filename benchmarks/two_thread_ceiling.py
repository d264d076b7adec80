"""What two threads can give on a machine: the ceiling a whole run's speed-up is measured against.

    python benchmarks/two_thread_ceiling.py [--samples 40] [--segments 6] [--steps 2000]

Four measurements, all in one process:

1. A perfectly parallel loop: an L1-resident multiply-add loop, the same on each thread and
   nothing shared, in calls of about 5 ms, for one second on one thread, then one second on
   two, ``--pairs`` times. Prints each pair's work on two threads over that on one and their
   median: what two threads can give at all in this phase of the machine. On two dedicated
   cores it is 2.00; on a shared virtual machine both cores can show 100 % user time and no steal
   while it swings between about 1.0 and 2.1 from one second to the next.
2. The cores side by side: both threads run the same work at once (the multiply-add loop,
   then a pointer chase through 512 KB, about 50 ms each), timed per thread with the
   time-stamp counter. Prints the spread of thread 1's cycles over thread 0's and, sample by
   sample, the mean of the two over the slower: the share of two cores that a perfectly
   balanced job with one barrier at its end keeps.
3. The static bench bed (``hopper-sim bench``'s settled 8750-particle bed, plastic, dt = 2e-5 s):
   the real kernel on a job whose four chunks cost within 2-4 % of each other and that never
   rebuilds its lists, so that what two threads lose on it is the machine's and the barriers',
   not the share's. One and two threads in turn, ``--segments`` times ``--steps`` steps each,
   the order reversed every segment, the first call after a switch untimed (the idle core's
   caches are cold then); prints each segment pair's one-thread time over the two-thread one
   and their median.
4. The same for the flowing thesis hopper at each of ``--flow-times`` s after its plate went
   (the states ``lammps_flowing.py`` caches; made if missing, a minute or two each), at the
   scene's dt, particles leaving removed as a run does: the kernel time (``Engine.time_kernel``)
   and the rebuilds' apart, and both together.
"""

from __future__ import annotations

import argparse
import copy
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit, prange

from hopper_sim.bench import BED_DT, bed
from hopper_sim.engine import team
from lammps_flowing import cache_path, load_state, make_state, our_engine, remove_below, scene_cfg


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


@njit(cache=True)
def _chase(nxt, steps):
    i = 0
    for _ in range(steps):
        i = nxt[i]
    return i


@njit(cache=True, parallel=True)
def _each_thread(a, reps, threads, out):
    """The multiply-add loop on each of ``threads`` threads, each on its own row of ``a``."""
    for w in prange(threads):
        out[w] = _multiply_add(a[w], reps)


def perfectly_parallel(pairs, reps=2000):
    """Work per second (calls of ``reps`` loops per thread) for one second on one thread, then
    one on two, ``pairs`` times; returns each pair's two-thread over one-thread work."""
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
            while time.perf_counter() - t0 < 1.0:
                _each_thread(a, reps, threads, out)
                calls += 1
            rate[threads] = calls * threads / (time.perf_counter() - t0)
        ratios.append(rate[2] / rate[1])
    return np.array(ratios)


@njit(cache=True, parallel=True)
def _side_by_side(a, nxt, reps, steps, out):
    """Each of two threads runs the same work on its own copy; out[w] = its cycles for each."""
    for w in prange(2):
        t0 = team.cycles()
        x = _multiply_add(a[w], reps)
        t1 = team.cycles()
        y = _chase(nxt[w], steps)
        t2 = team.cycles()
        out[w, 0], out[w, 1], out[w, 2] = t1 - t0, t2 - t1, x + y


def single_cycle(n, rng):
    """A random permutation that is one cycle through all n slots (Sattolo's algorithm), so a
    chase visits the whole array."""
    p = np.arange(n)
    for i in range(n - 1, 0, -1):
        j = rng.integers(0, i)
        p[i], p[j] = p[j], p[i]
    return p


def cores_side_by_side(samples):
    rng = np.random.default_rng(0)
    a = rng.random((2, 4096))
    nxt = np.stack([single_cycle(64 * 1024, rng) for _ in range(2)])
    out = np.zeros((2, 3))
    numba.set_num_threads(2)
    _side_by_side(a, nxt, 10, 10, out)
    cyc = []
    for _ in range(samples):
        _side_by_side(a, nxt, 20000, 5_000_000, out)
        cyc.append(out[:, :2].copy())
        time.sleep(0.1)
    cyc = np.array(cyc)  # sample, thread, work
    ratio = cyc[:, 1, :] / cyc[:, 0, :]
    kept = cyc.mean(axis=1) / cyc.max(axis=1)
    for k, name in enumerate(("multiply-add (L1)", "pointer chase (512 KB)")):
        print(f"  {name:>24}: thread 1 / thread 0 cycles {ratio[:, k].min():.2f}-{ratio[:, k].max():.2f} "
              f"(median {np.median(ratio[:, k]):.3f}); mean / slower: median {np.median(kept[:, k]):.3f}, "
              f"mean {kept[:, k].mean():.3f}")


def alternate(eng, segments, steps, y_exit=-np.inf):
    """One and two threads in turn on copies of ``eng``; per thread count, each segment's
    (kernel s, rebuild s)."""
    times = {1: [], 2: []}
    for s in range(segments):
        for threads in ((1, 2) if s % 2 == 0 else (2, 1)):
            e = copy.deepcopy(eng)
            numba.set_num_threads(threads)
            e.run(40)  # untimed: warms the caches of a core that was idle
            k0, r0 = e.time_kernel, e.time_rebuild
            for _ in range(steps // 40):
                e.run(40)
                remove_below(e, y_exit)
            times[threads].append((e.time_kernel - k0, e.time_rebuild - r0))
    return np.array(times[1]), np.array(times[2])


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--pairs", type=int, default=20)
    p.add_argument("--samples", type=int, default=40)
    p.add_argument("--segments", type=int, default=6)
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--flow-times", nargs="*", type=float, default=[1.0, 4.0, 7.0],
                   help="s after the plate went (none: skip)")
    p.add_argument("--workdir", default=str(Path(tempfile.gettempdir()) / "hopper_sim_lammps_flowing"))
    args = p.parse_args()
    if numba.config.NUMBA_NUM_THREADS < 2:
        raise SystemExit("needs 2 threads (numba.config.NUMBA_NUM_THREADS is 1)")
    ratio = perfectly_parallel(args.pairs)
    print(f"1. a perfectly parallel loop, 2 threads over 1, {args.pairs} pairs of seconds: "
          f"{ratio.min():.2f}-{ratio.max():.2f}, median {np.median(ratio):.3f}")
    print(f"2. the same work on both threads at once, {args.samples} samples:")
    cores_side_by_side(args.samples)
    print(f"3. static bench bed, {args.segments} segments of {args.steps} steps at 1 and 2 threads:")
    one, two = alternate(bed(8750, "plastic", 0.5, BED_DT, threads=1), args.segments, args.steps)
    ratio = one[:, 0] / two[:, 0]
    print(f"  kernel 1 / 2 threads: {' '.join(f'{r:.3f}' for r in ratio)}; median {np.median(ratio):.3f}")
    for t_flow in args.flow_times:
        path = cache_path(args.workdir, scene_cfg("plastic"), t_flow)
        if not path.exists():
            make_state(scene_cfg("plastic", ["threads=1"]), t_flow, path)
        scene_dt = argparse.Namespace(model="plastic", dt=None, set=[])
        eng = our_engine(scene_dt, load_state(path))
        print(f"4. flowing hopper at t = {t_flow:g} s, the scene's dt, same segments:")
        one, two = alternate(eng, args.segments, args.steps, -scene_cfg("plastic")["empty"]["exit_margin"])
        for k, name in enumerate(("kernel", "rebuilds")):
            ratio = one[:, k] / two[:, k]
            print(f"  {name} 1 / 2 threads: {' '.join(f'{r:.3f}' for r in ratio)}; median {np.median(ratio):.3f}")
        both = one.sum(axis=1) / two.sum(axis=1)
        print(f"  kernel + rebuilds: median {np.median(both):.3f}")


if __name__ == "__main__":
    main()
