"""Throughput grid: particle-steps per second against N, threads and contact laws.

    python benchmarks/throughput.py [--sizes 1000 8750 30000 100000] [--steps 1000] [--smoke]

Prints one JSON line per case and a table; cost per step should be linear in N. One bed per N
and law is settled (not timed) and timed with each thread count. LAMMPS side by
side: benchmarks/lammps_side_by_side.py.
"""

import argparse
import json

import numba
from common import SMOKE_HELP

from hopper_sim.bench import BED_DT, bed, same_bed, time_steps

CASES = [("plastic", 0.5), ("elastic", 0.0)]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--sizes", type=int, nargs="+", default=[1000, 8750, 30000, 100000])
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--smoke", action="store_true", help=SMOKE_HELP + " (200 particles, 20 steps)")
    args = p.parse_args()
    if args.smoke:
        args.sizes, args.steps = [200], 20
    threads = sorted({1, numba.config.NUMBA_NUM_THREADS})
    rows = []
    for n in args.sizes:
        for model, mu in CASES:
            # One settled bed per size and law (a bed settled under another law would relax).
            base = bed(n, model, mu, BED_DT, threads=max(threads))
            for t in threads:
                rate, wall = time_steps(same_bed(base, model, mu, t), args.steps)
                r = {"particles": n, "model": model, "friction": mu, "threads": t, "steps": args.steps,
                     "dt": base.dt, "wall_time_s": wall, "particle_steps_per_s": rate}
                print(json.dumps(r), flush=True)
                rows.append(r)
    print(f"\n{'N':>8} {'law':>18} {'threads':>7} {'Mparticle-steps/s':>18} {'ns/particle-step':>17}")
    for r in rows:
        law = f"{r['model']}, mu={r['friction']}"
        print(f"{r['particles']:>8} {law:>18} {r['threads']:>7} {r['particle_steps_per_s'] / 1e6:>18.2f} "
              f"{1e9 / r['particle_steps_per_s']:>17.1f}")


if __name__ == "__main__":
    main()
