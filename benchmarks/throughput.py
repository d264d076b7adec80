"""Throughput grid: particle-steps per second against N, threads and contact laws.

    python benchmarks/throughput.py [--sizes 1000 8750 30000 100000] [--steps 1000]

Prints one JSON line per case and a table; cost per step should be linear in N. Each bed is
settled first (not timed). Compare with LAMMPS side by side on the same machine (README).
"""

import argparse
import json

import numba

from hopper_sim.bench import run_bench

CASES = [("plastic", 0.5), ("elastic", 0.0)]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--sizes", type=int, nargs="+", default=[1000, 8750, 30000, 100000])
    p.add_argument("--steps", type=int, default=1000)
    args = p.parse_args()
    threads = sorted({1, numba.config.NUMBA_NUM_THREADS})
    rows = []
    for n in args.sizes:
        for model, mu in CASES:
            for t in threads:
                r = run_bench(n, args.steps, threads=t, model=model, friction=mu)
                print(json.dumps(r), flush=True)
                rows.append(r)
    print(f"\n{'N':>8} {'law':>18} {'threads':>7} {'Mparticle-steps/s':>18} {'ns/particle-step':>17}")
    for r in rows:
        law = f"{r['model']}, mu={r['friction']}"
        print(f"{r['particles']:>8} {law:>18} {r['threads']:>7} {r['particle_steps_per_s'] / 1e6:>18.2f} "
              f"{1e9 / r['particle_steps_per_s']:>17.1f}")


if __name__ == "__main__":
    main()
