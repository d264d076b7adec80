"""Whole discharge runs of the thesis cases: where the wall time goes, and particle-steps/s.

    python benchmarks/whole_run.py                        # 60/4.5 and 30/3.5 cm, 1 and 2 threads
    python benchmarks/whole_run.py --cases 60:0.045 --threads 1 --set neighbor.skin=0.3

Each run is the full thesis scene (8750 particles, 43 cm, plastic, seed 0, no frames) from the
fill to the end. Prints one JSON line per run and a table of the phase split: settle (the whole
fill), and in the discharge the compiled steps, the neighbour-list rebuilds and the rest
(checks, snapshots, kicks), with particle-steps per second of the whole run.

A small hopper of the same model runs first, so that no timed run pays for compiling the
kernels (after an edit of the engine, a minute; otherwise loading them, about a second): a
campaign compiles once per version of the code, not once per run. Its wall time is printed.
"""

from __future__ import annotations

import argparse
import json
import time

from hopper_sim.scene import config as scene_config
from hopper_sim.scene.discharge import run_discharge


def whole_run(angle, opening, threads, seed=0, model="plastic", extra=()):
    cfg = scene_config.resolve({}, [f"hopper.angle={angle}", f"hopper.opening={opening}",
                                    f"material.model={model}", f"seed={seed}", f"threads={threads}",
                                    "output.frames_per_second=0", *extra])
    rec = run_discharge(cfg, progress=False)
    return dict(angle=angle, opening=opening, model=model, seed=seed, threads=threads,
                status=rec.status, empty_time_s=rec.empty_time, steps=rec.steps,
                wall_s=rec.wall_time, particle_steps_per_s=rec.particle_steps / rec.wall_time,
                phases_s=rec.phase_seconds, rebuilds=rec.rebuilds, skin_m=cfg["neighbor"]["skin"],
                overrides=list(extra))


def warm_up(model, threads, extra=()):
    """Compile (or load) the kernels a thesis run of ``model`` uses: 200 particles, 0.05 s."""
    t0 = time.perf_counter()
    cfg = scene_config.resolve({}, ["container.width=0.1", "container.height=0.25",
                                    "particles.count=200", "time.max_time=0.05",
                                    f"material.model={model}", f"threads={threads}",
                                    "output.frames_per_second=0", *extra])
    run_discharge(cfg, progress=False)
    return time.perf_counter() - t0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", nargs="+", default=["60:0.045", "30:0.035"],
                   help="ANGLE:OPENING_M (default: %(default)s)")
    p.add_argument("--threads", nargs="+", type=int, default=[1, 2], help="default: %(default)s")
    p.add_argument("--seed", type=int, default=0, help="default: %(default)s")
    p.add_argument("--model", default="plastic", help="default: %(default)s")
    p.add_argument("--set", action="append", default=[], help="scene override KEY=VALUE")
    args = p.parse_args(argv)
    print(json.dumps({"warm_up_s": warm_up(args.model, args.threads[0], args.set)}), flush=True)
    rows = []
    for case in args.cases:
        angle, opening = (float(x) for x in case.split(":"))
        for threads in args.threads:
            row = whole_run(angle, opening, threads, args.seed, args.model, args.set)
            rows.append(row)
            print(json.dumps(row), flush=True)
    print(f"\n{'case':>11} {'thr':>3} {'wall s':>7} {'settle':>7} {'kernel':>7} {'rebuild':>7} "
          f"{'other':>6} {'rebuilds':>8} {'M p-steps/s':>11}")
    for r in rows:
        ph, wall = r["phases_s"], r["wall_s"]
        share = {k: 100 * v / wall for k, v in ph.items()}
        print(f"{r['angle']:>5g}/{100 * r['opening']:.1f}cm {r['threads']:>3} {wall:7.1f} "
              f"{share['settle']:6.1f}% {share['kernel']:6.1f}% {share['rebuild']:6.1f}% "
              f"{share['bookkeeping']:5.1f}% {r['rebuilds']['discharge']:>8} "
              f"{r['particle_steps_per_s'] / 1e6:11.2f}")


if __name__ == "__main__":
    main()
