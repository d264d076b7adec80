"""How far each thread's particles reach into the others' as the flow mixes: the share of the
pair list's entries that cross between chunks and between workers, with and without the
renumbering by place.

    python benchmarks/locality.py [--case 60:0.045] [--seconds 7] [--interval 1] [--sort 0 1000:rows 1000:hilbert]
        [--smoke]

The flowing thesis scene (full size, plastic, seed 0, frames off) for each ``--sort`` setting
(``EVERY`` or ``EVERY:ORDER``: ``neighbor.sort_every`` and ``neighbor.sort_order``; 0: never
sorted), one thread. At the plate's removal and every ``--interval`` s after it, the alive
particles' pair-list entries whose two particles lie in different chunks of the force pass (the
scene's chunks, four), and in chunks of different workers (two threads: ``team.blocks``), as a
share of all entries. A count, not a timing: it is the same on a busy machine as on an idle one.
Prints one JSON line per setting and time, then a table.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from common import SMOKE_HELP, SMOKE_SCENE, remove_below

from hopper_sim.engine import team
from hopper_sim.scene import config as scene_config
from hopper_sim.scene.discharge import Discharge


def crossing_shares(eng, workers=2) -> tuple[float, float]:
    """(between chunks, between workers): the share of the pair list's entries whose two
    particles the force pass gives to different chunks, or to chunks of different workers."""
    alive = eng.alive
    chunk = np.full(eng.n, -1, np.int64)
    chunk[alive] = np.arange(alive.size) * eng.chunks // max(alive.size, 1)  # kernel._chunk's split
    owner = team.blocks(eng.chunks, workers)
    start, nb_j = eng.nb[0], eng.nb[1]
    i = np.repeat(np.arange(eng.n), np.diff(start[: eng.n + 1]))
    j = nb_j[: start[eng.n]]
    both = (chunk[i] >= 0) & (chunk[j] >= 0)
    i, j = i[both], j[both]
    if not i.size:
        return float("nan"), float("nan")
    return float(np.mean(chunk[i] != chunk[j])), float(np.mean(owner[chunk[i]] != owner[chunk[j]]))


def measure(angle, opening, every, order, seconds, interval, smoke):
    cfg = scene_config.resolve({}, [f"hopper.angle={angle}", f"hopper.opening={opening}", "material.model=plastic",
                                    "seed=0", "threads=1", "output.frames_per_second=0",
                                    f"neighbor.sort_every={every}", f"neighbor.sort_order={order}"]
                               + (SMOKE_SCENE if smoke else []))
    d = Discharge(cfg, progress=False)
    eng = d.eng
    chunk = max(1, int(round(cfg["time"]["check_interval"] / eng.dt)))
    y_exit = -cfg["empty"]["exit_margin"]
    rows = []
    for k_sample in range(int(round(seconds / interval)) + 1):
        if k_sample:
            left = int(round(interval / eng.dt))
            while left > 0 and eng.alive.size:
                k = min(chunk, left)
                eng.run(k)
                left -= k
                remove_below(eng, y_exit)
        if not eng.alive.size:  # the hopper is empty: nothing left to share
            break
        chunks, workers = crossing_shares(eng)
        rows.append({"sort_every": every, "sort_order": order if every else "none",
                     "t_s": round(k_sample * interval, 6), "alive": int(eng.alive.size),
                     "crossing_chunks": chunks, "crossing_workers": workers})
        print(json.dumps(rows[-1]), flush=True)
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", default="60:0.045", help="angle:opening (deg:m)")
    ap.add_argument("--seconds", type=float, default=7.0, help="s of discharge after the plate went")
    ap.add_argument("--interval", type=float, default=1.0, help="s between two counts")
    ap.add_argument("--sort", nargs="+", default=["0", "1000:rows"], help="EVERY or EVERY:ORDER, each a setting")
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = ap.parse_args()
    angle, opening = (float(v) for v in args.case.split(":"))
    seconds, interval = (0.2, 0.1) if args.smoke else (args.seconds, args.interval)
    table = []
    for setting in args.sort:
        every, _, order = setting.partition(":")
        table += measure(angle, opening, int(every), order or "rows", seconds, interval, args.smoke)
    print(f"\n{'setting':>14} {'t (s)':>6} {'alive':>6} {'chunks':>8} {'workers':>8}")
    for r in table:
        name = "never" if not r["sort_every"] else f"{r['sort_order']} {r['sort_every']}"
        print(f"{name:>14} {r['t_s']:>6} {r['alive']:>6} {100 * r['crossing_chunks']:>7.2f}% "
              f"{100 * r['crossing_workers']:>7.2f}%")


if __name__ == "__main__":
    main()
