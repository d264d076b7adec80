"""What one campaign run costs around its simulation: each run is its own process (Snakemake's
script directive), which imports the package, warms its kernel version, simulates and writes.

    python benchmarks/job_overhead.py [--repeat 5] [--scene jamming|grid|FILE.yaml] [--smoke]

Runs the scene ``--repeat`` times, each in a fresh Python process exactly as the simulate rule
does (import, ``run_file.warm_kernels``, ``run_file.simulate_to_file`` with the run-file
check), and prints each process's phases and their medians: import, warm-up, the run's own wall
time (``wall_time`` in the file: build, fill, discharge), write-out and the whole process. The
kernels are compiled once beforehand, as a campaign does for its first runs.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml
from common import SMOKE_HELP, SMOKE_SCENE

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
from hopper_sim.run_file import warm_kernels
from hopper_sim.io.run_checks import check_run
from hopper_sim.run_file import simulate_to_file
t1 = time.perf_counter()
scene = json.loads(sys.argv[1])
warm = warm_kernels(scene)
t2 = time.perf_counter()
rec = simulate_to_file(scene, sys.argv[2], progress=False, check=check_run)
t3 = time.perf_counter()
print("PHASES", json.dumps(dict(import_s=t1 - t0, warm_s=warm, run_s=rec.wall_time,
                                write_s=t3 - t2 - rec.wall_time, empty_time=float(rec.empty_time))))
"""


def preset_scene(which):
    """The default preset's jamming-study scene (30 deg, D = 4.0 d, seed 0) or grid scene
    (60 deg, 4.5 cm, plastic, seed 0), resolved as the workflow resolves it."""
    from hopper_sim import campaign

    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    if which == "jamming":
        d = cfg["jamming"]["scene"]["particles"]["diameters"][0]
        return campaign.jamming_scene(cfg, {"angle": 30.0, "opening_m": 4.0 * d, "seed": 0})
    return campaign.scene_for(cfg, angle=60.0, opening=0.045, model="plastic", seed=0)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scene", default="jamming", help="jamming, grid or a scene YAML (default: %(default)s)")
    p.add_argument("--repeat", type=int, default=5, help="default: %(default)s")
    p.add_argument("--smoke", action="store_true",
                   help=SMOKE_HELP + " (the scene with 200 particles in a 10 cm box, 0.2 s, one process)")
    args = p.parse_args(argv)
    from hopper_sim.scene import config

    if args.scene in ("jamming", "grid"):
        scene = preset_scene(args.scene)
    else:
        scene = config.load(args.scene)
    if args.smoke:
        scene = config.resolve(scene, SMOKE_SCENE + ["time.max_time=0.2"])
        args.repeat = 1
    from hopper_sim.run_file import warm_kernels

    print(json.dumps({"compile_or_load_s": round(warm_kernels(scene), 2)}), flush=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            out = Path(tmp) / f"run{k}.nc"
            started = time.perf_counter()
            res = subprocess.run([sys.executable, "-c", CHILD, json.dumps(scene), str(out)],
                                 capture_output=True, text=True)
            total = time.perf_counter() - started
            if res.returncode != 0:
                sys.exit(res.stderr[-2000:])
            row = json.loads(res.stdout.split("PHASES", 1)[1])
            row["process_s"] = total
            rows.append(row)
            print(json.dumps({k: round(v, 3) for k, v in row.items()}), flush=True)
    keys = ("import_s", "warm_s", "run_s", "write_s", "process_s")
    print("median: " + ", ".join(f"{k} {statistics.median(r[k] for r in rows):.2f}" for k in keys))


if __name__ == "__main__":
    main()
