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

import dataclasses
import json

from common import bed_arguments, bed_engine, best_rate

from hopper_sim import bench

THICKNESS = 0.0032  # m, the thesis' disks
PLATES = {"plate_friction": 0.5, "plate_load": 0.2}


def main():
    args = bed_arguments(__doc__.split("\n")[0], particles=2000, steps=400)
    bed = bench.bed(args.particles, model="elastic", threads=args.threads)
    rates = {}
    for name, extra in (("no_plates", {}), ("plates", PLATES)):
        eng = bed_engine(bed, args.threads, dataclasses.replace(bed.contact, **extra),
                         shape="disk", thickness=THICKNESS)
        rates[name] = best_rate(eng, args.steps, args.blocks)
    print(json.dumps({"particles": int(bed.alive.size), "threads": args.threads, "dt": bed.dt,
                      "steps": args.steps, "blocks": args.blocks,
                      "no_plates_particle_steps_per_cpu_s": rates["no_plates"][0],
                      "plates_particle_steps_per_cpu_s": rates["plates"][0],
                      "no_plates_over_plates_cpu": rates["no_plates"][0] / rates["plates"][0],
                      "no_plates_over_plates_wall": rates["no_plates"][1] / rates["plates"][1]}))


if __name__ == "__main__":
    main()
