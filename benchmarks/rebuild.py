"""The cost of one neighbour-list rebuild on the flowing thesis hopper, against one step.

    python benchmarks/rebuild.py [--threads 1 2] [--repeats 200] [--blocks 5] [--set KEY=VALUE ...]

The state is lammps_flowing.py's: the thesis case (theta = 60 deg, D = 4.5 cm, 8750 particles,
plastic) 1.0 s after the plate went (cached in the system's temp folder), advanced 2000 steps at
dt = 2e-5 s so that the lists carry contact history. Times ``Engine.rebuild()`` (pair and wall
lists, history carried) and ``Engine.run(1)`` (one step, Python call included), each the best of
``--blocks`` blocks of ``--repeats`` calls: on a shared machine the best block is the one least
disturbed. Prints one JSON line per thread count: milliseconds per rebuild and per step, and
their ratio (how many steps one rebuild costs).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numba

from lammps_flowing import CHUNK, advance, cache_path, load_state, make_state, our_engine, scene_cfg


def flowing_engine(threads, workdir, sets=()):
    cfg = scene_cfg("plastic")
    path = cache_path(workdir, cfg, 1.0)
    if not path.exists():
        make_state(cfg, 1.0, path)
    eng = our_engine(argparse.Namespace(dt=2e-5, model="plastic", set=list(sets)), load_state(path),
                     threads)
    numba.set_num_threads(threads)
    advance(eng, 50 * CHUNK)
    return eng


def best_ms(call, repeats, blocks):
    call()  # compiled and warm
    best = float("inf")
    for _ in range(blocks):
        t0 = time.perf_counter()
        for _ in range(repeats):
            call()
        best = min(best, (time.perf_counter() - t0) / repeats * 1e3)
    return best


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    p.add_argument("--repeats", type=int, default=200)
    p.add_argument("--blocks", type=int, default=5)
    p.add_argument("--workdir", default=str(Path(tempfile.gettempdir()) / "hopper_sim_lammps_flowing"))
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="scene override, e.g. neighbor.horizon=0 (repeatable)")
    args = p.parse_args()
    for threads in args.threads:
        eng = flowing_engine(threads, args.workdir, args.set)
        rebuild = best_ms(eng.rebuild, args.repeats, args.blocks)
        step = best_ms(lambda: eng.run(1), args.repeats, args.blocks)
        print(json.dumps({"threads": threads, "particles": int(eng.alive.size),
                          "pair_entries": eng.pair_entries(), "wall_entries": eng.wall_entries(),
                          "skin_m": eng.skin, "skin_horizon_steps": eng.skin_horizon,
                          "rebuild_ms": round(rebuild, 4), "step_ms": round(step, 4),
                          "steps_per_rebuild_cost": round(rebuild / step, 2)}), flush=True)


if __name__ == "__main__":
    main()
