"""The calibrated disk scene beside the thesis sphere scene: wall time over the fill and the first
seconds of the discharge, both timed in one run.

    python benchmarks/disk_vs_sphere.py [--case 60:0.045] [--seconds 2] [--rounds 1] [--smoke]
    python benchmarks/disk_vs_sphere.py --disk-preset config/calibrate_sequential.yaml

Each side is a full-size run of its preset's scene at the case, seed 0, one thread, frames off,
stopped ``--seconds`` after the plate went: the sphere side ``config/thesis.yaml`` (its grid's
first model, the thesis' plastic law), the disk side ``config/calibrated.yaml`` (disks between
plates) or ``--disk-preset`` (a preset, or a calibration overlay on the thesis preset: its scene
and model at the middle of its fitted range). The two run at the same time, one process on each
core, so that both see the same phase of the machine; a round swaps which starts first. Prints
one JSON line per side and round (wall time of the fill and of the discharge, particle-steps
per second, dt) and one line per round with the disk / sphere wall-time ratio; with
``--rounds N`` a last line with the median ratio.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

import yaml

from common import SMOKE_HELP, SMOKE_SCENE

from hopper_sim import campaign
from hopper_sim.scene.discharge import run_discharge

REPO = Path(__file__).resolve().parents[1]
SPHERE_PRESET = REPO / "config" / "thesis.yaml"
DISK_PRESET = REPO / "config" / "calibrated.yaml"


def preset_scene(path, angle, opening, seed=0):
    """The resolved one-thread scene of a preset's run at (angle, opening, seed). A calibration
    overlay (a file with no ``grid:``, read over the thesis preset) gives its calibration scene
    with the model's keys and each free parameter at the geometric middle of its range."""
    cfg = yaml.safe_load(Path(path).read_text())
    if "grid" not in cfg:
        base = yaml.safe_load(SPHERE_PRESET.read_text())
        cfg = campaign.deep_merge(base, cfg)
        cal = cfg["calibration"]
        over = campaign.deep_merge(cal.get("model"), {})
        for key, (lo, hi) in campaign.free_parameters(cal).items():
            campaign.set_dotted(over, key, math.sqrt(lo * hi) if lo > 0 else (lo + hi) / 2)
        run = dict(angle=angle, opening=opening, seed=seed, over=over)
        return campaign.calibration_scene(cfg, run)
    model = cfg["grid"]["models"][0]
    return campaign.scene_for(cfg, angle, opening, model, seed)


def one_side(path, angle, opening, seconds, smoke):
    """Run one side in this process; returns its JSON row."""
    from hopper_sim.scene import config as scene_config

    scene = preset_scene(path, angle, opening)
    overrides = ["output.frames_per_second=0", "output.forces_at_jams=0", "output.force_times=[]",
                 f"time.max_time={seconds}", "threads=1"] + (SMOKE_SCENE if smoke else [])
    scene.pop("threads", None)
    cfg = scene_config.resolve(scene, overrides)
    t0 = time.perf_counter()
    rec = run_discharge(cfg, progress=False)
    wall = time.perf_counter() - t0
    phases = rec.phase_seconds
    fill = phases.get("settle", math.nan)
    return {"preset": Path(path).name, "shape": cfg["particles"]["shape"], "model": cfg["material"]["model"],
            "particles": int(cfg["particles"]["count"]), "dt": rec.dt, "seconds": seconds,
            "wall_s": wall, "fill_wall_s": fill, "discharge_wall_s": wall - fill,
            "particle_steps_per_s": rec.particle_steps / max(rec.wall_time, 1e-9)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", default="60:0.045", help="angle:opening (deg:m), default 60:0.045")
    ap.add_argument("--seconds", type=float, default=2.0, help="s of discharge after the plate went")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--disk-preset", default=str(DISK_PRESET))
    ap.add_argument("--sphere-preset", default=str(SPHERE_PRESET))
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    ap.add_argument("--side", help=argparse.SUPPRESS)  # a child process: run that preset only
    args = ap.parse_args()
    angle, opening = (float(v) for v in args.case.split(":"))
    seconds = 0.2 if args.smoke else args.seconds
    if args.side:
        print(json.dumps(one_side(args.side, angle, opening, seconds, args.smoke)))
        return
    ratios = []
    for k in range(args.rounds):
        sides = [args.sphere_preset, args.disk_preset][:: 1 if k % 2 == 0 else -1]
        procs = [subprocess.Popen([sys.executable, __file__, "--side", s, "--case", args.case,
                                   "--seconds", str(args.seconds)] + (["--smoke"] if args.smoke else []),
                                  stdout=subprocess.PIPE, text=True) for s in sides]
        rows = {}
        for p in procs:
            out, _ = p.communicate()
            if p.returncode:
                raise SystemExit(f"a side failed with exit status {p.returncode}")
            row = json.loads(out.strip().splitlines()[-1])
            rows[row["shape"]] = row
            print(json.dumps(dict(row, round=k)))
        ratio = rows["disk"]["wall_s"] / rows["sphere"]["wall_s"]
        ratios.append(ratio)
        print(json.dumps({"round": k, "disk_over_sphere_wall": ratio,
                          "disk_over_sphere_fill": rows["disk"]["fill_wall_s"] / rows["sphere"]["fill_wall_s"],
                          "disk_over_sphere_discharge":
                              rows["disk"]["discharge_wall_s"] / rows["sphere"]["discharge_wall_s"]}))
    if args.rounds > 1:
        print(json.dumps({"rounds": args.rounds, "median_disk_over_sphere_wall": statistics.median(ratios)}))


if __name__ == "__main__":
    main()
