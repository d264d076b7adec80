"""Spheres against disks on the same static bed: what the disk line contact costs per particle-step.

    python benchmarks/shapes.py [--particles 8750] [--steps 500] [--blocks 3] [--threads 1] [--smoke]

The settled bench bed (``hopper_sim.bench.bed``: the thesis mixture in a closed box, elastic law,
mu = 0.5, dt = 2e-5 s) is given to two engines that differ only in the contact geometry: Hertz
spheres, and disks of the thesis' 0.32 cm thickness (Hertz's line contact, read from its table:
docs/model.md#disks). The bed is settled as spheres: on it the disks still move (about nine times
the spheres' list rebuilds over the timed steps), which is part of what the ratio measures. Each runs ``--steps`` untimed steps, then the best of ``--blocks`` timed blocks of
``--steps``. Prints one JSON line: particle-steps per second of each and their ratio.
"""

from __future__ import annotations

import json

from common import bed_arguments, bed_engine, best_rate

from hopper_sim import bench

THICKNESS = 0.0032  # m, the thesis' disks


def main():
    args = bed_arguments(__doc__.split("\n")[0], particles=8750, steps=500)
    bed = bench.bed(args.particles, model="elastic", threads=args.threads)
    rates = {}
    for shape, extra in (("sphere", {}), ("disk", {"thickness": THICKNESS})):
        eng = bed_engine(bed, args.threads, shape=shape, **extra)
        rates[shape] = best_rate(eng, args.steps, args.blocks)[1]  # by the wall clock
    print(json.dumps({"particles": int(bed.alive.size), "threads": args.threads, "dt": bed.dt,
                      "sphere_particle_steps_per_s": rates["sphere"],
                      "disk_particle_steps_per_s": rates["disk"],
                      "sphere_over_disk": rates["sphere"] / rates["disk"]}))


if __name__ == "__main__":
    main()
