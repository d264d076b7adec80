"""How the chunks' costs differ through the thesis fill and discharge, and how well the team's
shares of them balance two workers.

    python benchmarks/chunk_costs.py [--every 0.1] [--discharge 2.0] [--workers 2]

Runs the thesis case (theta = 60 deg, D = 4.5 cm, plastic, 8750 particles, seed 0) on one
thread: the fill, then (``--discharge`` s) the discharge. The kernel counts the time-stamp
cycles of each chunk's force passes and reductions (what ``team.plan`` shares the chunks out
by); for each interval of ``--every`` s this prints each chunk's share of them and, for
``--workers`` workers, the busiest worker's cost over the mean for the even runs of chunks
(``team.blocks``: the share before any cost is measured), for even chunks against odd (an
earlier share) and for the share ``team.plan`` makes of those same costs. 1.00 is a
perfect balance; a two-thread step waits at each barrier for the busiest worker.
"""

from __future__ import annotations

import argparse
import json

import numba
import numpy as np

from hopper_sim.engine import team
from lammps_flowing import remove_below
from hopper_sim.scene.config import resolve
from hopper_sim.scene.build import build
from hopper_sim.scene.fill import settle


def busiest_over_mean(cost, share, workers):
    load = np.bincount(share, weights=cost, minlength=workers)
    return load.max() / load.mean()


def report(eng, workers, label):
    """One row: the chunks' cycles since the last row (the engine's own counts, which it never
    resets on one worker), then zeroed for the next."""
    cost = eng._chunk_cost[:, 0].astype(float)
    eng._chunk_cost[:] = 0
    runs = team.blocks(eng.chunks, workers)
    even_odd = np.arange(eng.chunks) % workers
    planned = team.plan(cost, runs, workers)
    print(json.dumps({"state": label, "t": round(eng.t, 3),
                      "chunk_shares": [round(x, 3) for x in cost / cost.sum()],
                      "even_runs": round(busiest_over_mean(cost, runs, workers), 3),
                      "even_odd": round(busiest_over_mean(cost, even_odd, workers), 3),
                      "planned": round(busiest_over_mean(cost, planned, workers), 3),
                      "planned_share": planned.tolist()}), flush=True)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--every", type=float, default=0.1, help="s of simulated time per row")
    p.add_argument("--discharge", type=float, default=2.0, help="s of discharge after the fill")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = p.parse_args()
    cfg = resolve({}, ["hopper.angle=60", "hopper.opening=0.045", "material.model=plastic",
                       "threads=1", "output.frames_per_second=0", *args.set])
    scene = build(cfg)
    eng = scene.engine
    numba.set_num_threads(1)
    eng._chunk_cost[:] = 0
    due = [args.every]

    def row_when_due(t, ke):  # the fill's own loop calls this after each of its checks
        if t >= due[0] - 1e-12:
            report(eng, args.workers, "fill")
            due[0] += args.every

    f = cfg["fill"]
    settle(eng, f["max_time"], f["kinetic_energy"], drag=f["drag"], progress=row_when_due)
    eng.walls.active[scene.wall_ids["plate"]] = False
    eng.invalidate()
    eng._chunk_cost[:] = 0
    steps = max(1, int(round(args.every / eng.dt)))
    y_exit = -cfg["empty"]["exit_margin"]
    for _ in range(int(round(args.discharge / args.every))):
        remove_below(eng, y_exit)
        eng.run(steps)
        report(eng, args.workers, "discharge")

if __name__ == "__main__":
    main()
