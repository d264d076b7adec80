"""Whole discharge runs of the thesis cases: where the wall time goes, and particle-steps/s.

    python benchmarks/whole_run.py                        # 60/4.5 and 30/3.5 cm, 1 and 2 threads
    python benchmarks/whole_run.py --cases 60:0.045 --threads 1 --set neighbor.skin=0.3
    python benchmarks/whole_run.py --cases 60:0.045 --threads 1 --static-beside

Each run is the full thesis scene (8750 particles, 43 cm, plastic, seed 0, no frames) from the
fill to the end. Prints one JSON line per run and a table of the phase split: settle (the whole
fill), and in the discharge the compiled steps, the neighbour-list rebuilds and the rest
(checks, snapshots, kicks), with particle-steps per second of the whole run.

A small hopper of the same model runs first, so that no timed run pays for compiling the
kernels (after an edit of the engine, a minute; otherwise loading them, about a second): a
campaign compiles once per version of the code, not once per run. Its wall time is printed.

``--rounds N`` runs every case N times at each thread count, the thread order reversed from one
round to the next (1, 2; 2, 1; ...), and prints for each case the median over the rounds of
the one-thread run's wall time over the two-thread run's beside it: a ratio of neighbours, which
the machine's slow and fast phases shift far less than a ratio of runs taken minutes apart.

``--ceiling PAIRS`` (with ``--threads 1 2``) measures before the first round and after every
round what two threads can give at all in that phase of the machine: the perfectly parallel loop
(``common.perfectly_parallel``: one second on one thread, one on two, PAIRS times; median of the
pairs' ratios). Each round's speed-up is then printed beside the mean of the two loops that
bracket it, and as a share of that: on a shared 2-vCPU virtual machine that
loop itself can swing from one second to the next, and its median over half a minute within
an hour.

``--static-beside`` (one-thread rows only) runs the static-bed bench (``hopper-sim bench``'s
settled 8750-particle bed, plastic, dt = 2e-5 s) on the other core for as long as the whole runs
last, in calls of 8000 steps, and prints each whole run over the median of the calls that ran
within it: both then see the same phase of a machine whose speed swings by up to ±20 % within
an hour, which back-to-back figures do not. The bench's bed steps at dt = 2e-5 s, the thesis
cases at their automatic 5.02e-5 s: a resting bed costs the same at any step, but each step of a
flow carries 2.5 times the motion (contacts that open, close, slide and yield), so
``--set time.dt=2e-5`` sets the whole run beside the bench at the bench's own step.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import subprocess
import sys
import time

import numpy as np

from hopper_sim.scene import config as scene_config
from hopper_sim.scene.discharge import run_discharge
from common import SMOKE_HELP, SMOKE_SCENE, perfectly_parallel


def whole_run(angle, opening, threads, seed=0, model="plastic", extra=()):
    cfg = scene_config.resolve({}, [f"hopper.angle={angle}", f"hopper.opening={opening}",
                                    f"material.model={model}", f"seed={seed}", f"threads={threads}",
                                    "output.frames_per_second=0", *extra])
    rec = run_discharge(cfg, progress=False)
    return dict(angle=angle, opening=opening, model=model, seed=seed, threads=threads,
                status=rec.status, empty_time_s=rec.empty_time, steps=rec.steps,
                dt_s=rec.dt, wall_s=rec.wall_time, particle_steps_per_s=rec.particle_steps / rec.wall_time,
                phases_s=rec.phase_seconds, rebuilds=rec.rebuilds, skin_m=cfg["neighbor"]["skin"],
                overrides=list(extra))


def thread_speed_ups(rows, threads):
    """{(angle, opening, t): [wall time on threads[0] over that on t, each round]} for every
    other thread count t: each ratio of two runs of one round, taken one after the other."""
    wall = {(r["angle"], r["opening"], r["threads"], r["round"]): r["wall_s"] for r in rows}
    out = {}
    for (angle, opening, t, rnd), w in sorted(wall.items()):
        if t != threads[0]:
            out.setdefault((angle, opening, t), []).append(wall[angle, opening, threads[0], rnd] / w)
    return out


def loop_ratio(angle, opening, after_round, pairs):
    """The perfectly parallel loop's two-over-one-thread ratio now (median of ``pairs``), printed."""
    loop = float(np.median(perfectly_parallel(pairs)))
    print(json.dumps({"angle": angle, "opening": opening, "after_round": after_round,
                      "perfectly_parallel_2_over_1": loop}), flush=True)
    return loop


def warm_up(model, threads, extra=()):
    """Compile (or load) the kernels a thesis run of ``model`` uses: 200 particles, 0.15 s of
    discharge, long enough for grains to leave and with a force snapshot at 0.01 s, so that the
    first timed run compiles nothing (after an edit of the engine, a first full run otherwise
    paid 4-7 s for what a shorter warm-up had not reached)."""
    t0 = time.perf_counter()
    cfg = scene_config.resolve({}, ["container.width=0.1", "container.height=0.25",
                                    "particles.count=200", "time.max_time=0.15",
                                    "output.force_times=[0.01]",
                                    f"material.model={model}", f"threads={threads}",
                                    "output.frames_per_second=0", *extra])
    run_discharge(cfg, progress=False)
    return time.perf_counter() - t0


def static_loop(steps=8000):
    """The static bed, timed call after call until SIGTERM: one JSON line per call, with its
    wall-clock start and end (``time.time``), after a line {"ready": true} once the bed is
    settled."""
    from hopper_sim.bench import BED_DT, bed, time_steps
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    eng = bed(8750, "plastic", 0.5, BED_DT, threads=1)
    print(json.dumps({"ready": True}), flush=True)
    while not stop:
        t0 = time.time()
        rate, _ = time_steps(eng, steps)  # the bench's own timing
        print(json.dumps({"start": t0, "end": time.time(), "particle_steps_per_s": rate}), flush=True)


class StaticBeside:
    """The static bench in a child process, on the other core; ``within(t0, t1)`` gives the
    throughputs of its calls that began and ended inside a wall-clock interval."""

    def __enter__(self):
        self.proc = subprocess.Popen([sys.executable, __file__, "--static-loop"], stdout=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        if not line.strip():
            raise SystemExit("the static bench beside did not start")
        return self

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        out, _ = self.proc.communicate()
        self.calls = [json.loads(x) for x in out.splitlines() if x.strip()]

    def within(self, t0, t1):
        return [c["particle_steps_per_s"] for c in self.calls if c["start"] >= t0 and c["end"] <= t1]

    def __exit__(self, *exc):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", nargs="+", default=["60:0.045", "30:0.035"],
                   help="ANGLE:OPENING_M (default: %(default)s)")
    p.add_argument("--threads", nargs="+", type=int, default=[1, 2], help="default: %(default)s")
    p.add_argument("--seed", type=int, default=0, help="default: %(default)s")
    p.add_argument("--model", default="plastic", help="default: %(default)s")
    p.add_argument("--set", action="append", default=[], help="scene override KEY=VALUE")
    p.add_argument("--rounds", type=int, default=1,
                   help="runs per case and thread count, the thread order alternating (default: 1)")
    p.add_argument("--static-beside", action="store_true",
                   help="time the static-bed bench on the other core meanwhile (one-thread rows only)")
    p.add_argument("--ceiling", type=int, default=0, metavar="PAIRS",
                   help="before the first round and after each, the perfectly parallel loop's 2-over-1 "
                        "ratio (PAIRS pairs of seconds)")
    p.add_argument("--static-loop", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--smoke", action="store_true",
                   help=SMOKE_HELP + " (60 deg, 4.5 cm, 200 particles in a 10 cm box, one thread)")
    args = p.parse_args(argv)
    if args.smoke:
        args.cases, args.threads, args.set = ["60:0.045"], [1], SMOKE_SCENE + args.set
    if args.static_loop:
        return static_loop()
    if args.ceiling and args.threads != [1, 2]:
        p.error(f"--ceiling needs --threads 1 2 (got {args.threads})")
    if args.static_beside and args.threads != [1]:
        p.error(f"--static-beside needs --threads 1 (got {args.threads}): the bench takes the other core")
    print(json.dumps({"warm_up_s": warm_up(args.model, args.threads[0], args.set)}), flush=True)
    rows = []
    beside = StaticBeside() if args.static_beside else None
    spans = []
    ceilings = {}  # (angle, opening): the loop's median before the first round and after each
    with beside or contextlib.nullcontext():
        for case in args.cases:
            angle, opening = (float(x) for x in case.split(":"))
            if args.ceiling:
                ceilings[angle, opening] = [loop_ratio(angle, opening, -1, args.ceiling)]
            for r in range(args.rounds):
                for threads in (args.threads if r % 2 == 0 else args.threads[::-1]):
                    t0 = time.time()
                    row = whole_run(angle, opening, threads, args.seed, args.model, args.set)
                    row["round"] = r
                    spans.append((t0, time.time()))
                    rows.append(row)
                    print(json.dumps(row), flush=True)
                if args.ceiling:
                    ceilings[angle, opening].append(loop_ratio(angle, opening, r, args.ceiling))
        if beside is not None:
            beside.stop()
            for row, (t0, t1) in zip(rows, spans):
                static = beside.within(t0, t1)
                if not static:  # a run shorter than one call of the bench
                    raise SystemExit(f"no static-bench call ran within the {row['angle']:g} deg run")
                row["static_beside"] = dict(calls=len(static), median=float(np.median(static)),
                                            low=min(static), high=max(static))
                row["whole_over_static"] = row["particle_steps_per_s"] / row["static_beside"]["median"]
                print(json.dumps({k: row[k] for k in ("angle", "opening", "static_beside", "whole_over_static")}))
    speed_ups = thread_speed_ups(rows, args.threads)
    print(f"\n{'case':>11} {'thr':>3} {'dt s':>8} {'wall s':>7} {'settle':>7} {'kernel':>7} {'rebuild':>7} "
          f"{'other':>6} {'rebuilds':>8} {'M p-steps/s':>11}" + ("  static beside  whole/static" if beside else ""))
    for r in rows:
        ph, wall = r["phases_s"], r["wall_s"]
        share = {k: 100 * v / wall for k, v in ph.items()}
        print(f"{r['angle']:>5g}/{100 * r['opening']:.1f}cm {r['threads']:>3} {r['dt_s']:8.2e} {wall:7.1f} "
              f"{share['settle']:6.1f}% {share['kernel']:6.1f}% {share['rebuild']:6.1f}% "
              f"{share['bookkeeping']:5.1f}% {r['rebuilds']['discharge']:>8} "
              f"{r['particle_steps_per_s'] / 1e6:11.2f}"
              + (f"  {r['static_beside']['median'] / 1e6:11.2f} M  {r['whole_over_static']:12.3f}" if beside else ""))
    for (angle, opening, threads), ratios in speed_ups.items():
        print(f"{angle:g}/{100 * opening:.1f}cm: {threads} threads over {args.threads[0]}, round by round "
              f"{', '.join(f'{x:.3f}' for x in ratios)}; median {np.median(ratios):.3f}")
        if (angle, opening) in ceilings and threads == 2:
            loops = ceilings[angle, opening]
            brackets = [0.5 * (a + b) for a, b in zip(loops, loops[1:])]
            shares = [x / c for x, c in zip(ratios, brackets)]
            print(f"{'':>11}  the perfectly parallel loop {', '.join(f'{c:.3f}' for c in loops)} (before the "
                  f"first round, after each); each round over the mean of the two around it "
                  f"{', '.join(f'{x:.3f}' for x in shares)}, median {np.median(shares):.3f}")


if __name__ == "__main__":
    main()
