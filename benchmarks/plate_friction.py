"""What the plates' face friction costs per particle-step, on the same static bed of disks.

    python benchmarks/plate_friction.py [--particles 2000] [--steps 400] [--blocks 3] [--threads 1] [--smoke]

The settled bench bed (``hopper_sim.bench.bed``: the thesis mixture in a closed box, elastic law,
mu = 0.5, dt = 2e-5 s) is given to two engines of disks (the thesis' 0.32 cm thickness) that
differ only in the plates: none, and mu_p = 0.5 at a load of 0.2 of each disk's weight. Each
runs ``--steps`` untimed steps, then the best of ``--blocks`` timed blocks of ``--steps``.
Prints one JSON line: particle-steps per CPU second of each and their ratio (the wall-clock
ratio beside it).
"""

from __future__ import annotations

import argparse
import dataclasses
import json

from common import SMOKE_HELP, best_rate

from hopper_sim import bench
from hopper_sim.engine.simulation import Engine

THICKNESS = 0.0032  # m, the thesis' disks
PLATES = {"plate_friction": 0.5, "plate_load": 0.2}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--particles", type=int, default=2000)
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--blocks", type=int, default=3)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--smoke", action="store_true", help=SMOKE_HELP + " (200 particles, 20 steps, 1 block)")
    args = p.parse_args()
    if args.smoke:
        args.particles, args.steps, args.blocks = 200, 20, 1
    bed = bench.bed(args.particles, model="elastic", threads=args.threads)
    a = bed.alive
    rates = {}
    for name, extra in (("no_plates", {}), ("plates", PLATES)):
        contact = dataclasses.replace(bed.contact, **extra)
        eng = Engine(bed.pos[a], bed.radius[a], contact, walls=bed.walls, dt=bed.dt,
                     threads=args.threads, skin=bed.skin, shape="disk", thickness=THICKNESS)
        rates[name] = best_rate(eng, args.steps, args.blocks)
    print(json.dumps({"particles": int(a.size), "threads": args.threads, "dt": bed.dt,
                      "steps": args.steps, "blocks": args.blocks,
                      "no_plates_particle_steps_per_cpu_s": rates["no_plates"][0],
                      "plates_particle_steps_per_cpu_s": rates["plates"][0],
                      "no_plates_over_plates_cpu": rates["no_plates"][0] / rates["plates"][0],
                      "no_plates_over_plates_wall": rates["no_plates"][1] / rates["plates"][1]}))


if __name__ == "__main__":
    main()
