"""Full-size thesis cases run to the end: outcome, deepest overlap and deep contacts per run.

    python benchmarks/thesis_cases.py --threads 1 --out thesis_cases_1.jsonl
    python benchmarks/thesis_cases.py --threads 2 --cases 60:0.045 --seeds 0

Each case is the thesis scene (8750 particles, 43 cm, plastic unless --model) with the given
angle and opening; one JSON line per run (appended as each run ends) and a table at the end.
Runs with the same config and seed must give the same exits at any thread count: the line
carries a hash of the exit record to compare.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time

import numpy as np

from common import SMOKE_HELP, SMOKE_SCENE

from hopper_sim.errors import SimulationError
from hopper_sim.scene import config as scene_config
from hopper_sim.scene.discharge import run_discharge

DEFAULT_CASES = ["60:0.045", "30:0.035", "0:0.029"]


def run_case(angle, opening, model, seed, threads, extra=()):
    cfg = scene_config.resolve({}, [f"hopper.angle={angle}", f"hopper.opening={opening}",
                                    f"material.model={model}", f"seed={seed}", f"threads={threads}",
                                    "output.frames_per_second=0", *extra])
    t0 = time.perf_counter()
    row = dict(angle=angle, opening=opening, model=model, seed=seed, threads=threads)
    try:
        rec = run_discharge(cfg, progress=False)
    except SimulationError as exc:
        row.update(finished=False, error=str(exc), wall_s=time.perf_counter() - t0)
        return row
    exits = np.asarray(rec.exit_time) / rec.dt
    digest = hashlib.sha256(np.round(exits).astype(np.int64).tobytes()
                            + np.asarray(rec.exit_particle, np.int64).tobytes()).hexdigest()[:16]
    row.update(finished=True, status=rec.status, empty_time_s=rec.empty_time,
               end_time_s=rec.end_time, jams=len(rec.jam_time), releases=len(rec.kick_time),
               release=cfg["jam"]["release"],
               largest_release_MgD=max(rec.kick_energy_fraction, default=0.0),
               residual=rec.residual, max_overlap=rec.max_overlap,
               max_overlap_time_s=rec.max_overlap_time,
               max_overlap_xy_m=list(rec.max_overlap_position),
               deep_contacts_max=rec.deep_contacts_max, wall_s=rec.wall_time,
               particle_steps_per_s=rec.particle_steps / rec.wall_time, exits_sha=digest)
    return row


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", nargs="+", default=DEFAULT_CASES, help="ANGLE:OPENING_M (default: %(default)s)")
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3], help="default: %(default)s")
    p.add_argument("--model", default="plastic", help="default: %(default)s")
    p.add_argument("--threads", type=int, default=1, help="default: %(default)s")
    p.add_argument("--first-seed-only", nargs="*", default=["0:0.029"],
                   help="cases run for the first seed only (default: %(default)s, the slowest)")
    p.add_argument("--set", action="append", default=[], help="extra scene override KEY=VALUE")
    p.add_argument("--out", default=None, help="append one JSON line per run to this file")
    p.add_argument("--smoke", action="store_true",
                   help=SMOKE_HELP + " (60 deg, 4.5 cm, seed 0, 200 particles in a 10 cm box)")
    args = p.parse_args(argv)
    if args.smoke:
        args.cases, args.seeds, args.set = ["60:0.045"], [0], SMOKE_SCENE + args.set
    rows = []
    for case in args.cases:
        angle, opening = (float(x) for x in case.split(":"))
        seeds = args.seeds[:1] if case in args.first_seed_only else args.seeds
        for seed in seeds:
            row = run_case(angle, opening, args.model, seed, args.threads, args.set)
            rows.append(row)
            print(json.dumps(row), flush=True)
            if args.out:
                with open(args.out, "a") as fh:
                    fh.write(json.dumps(row) + "\n")
    print(f"\n{'case':>12} {'seed':>4} {'thr':>3} {'outcome':>10} {'empty s':>8} {'jams':>4} "
          f"{'max ov':>7} {'>10 %':>6} {'wall s':>7}")
    for r in rows:
        outcome = r.get("status", "ABORTED")
        print(f"{r['angle']:>5g}/{r['opening'] * 100:.1f}cm {r['seed']:>4} {r['threads']:>3} {outcome:>10} "
              f"{r.get('empty_time_s', float('nan')):8.2f} {r.get('jams', 0):>4} "
              f"{r.get('max_overlap', float('nan')):7.3f} {r.get('deep_contacts_max', 0):>6} {r['wall_s']:7.0f}")


if __name__ == "__main__":
    main()
