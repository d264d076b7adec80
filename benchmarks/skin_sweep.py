"""The neighbour-list skin policy on the flowing thesis hopper: what each setting costs.

    python benchmarks/skin_sweep.py [--steps 4000] [--repeat 2] [--dt DT]
        [--settings 0.5:0 0.15:40 ...] [--workdir DIR]

Each setting is REST_SKIN:HORIZON (``neighbor.skin``, a fraction of the smallest diameter, and
``neighbor.horizon``, steps; 0 = one skin for all). All start from the same state, the thesis
scene (60 deg, 4.5 cm, plastic) 1.0 s after the plate went, made and cached as
``benchmarks/lammps_flowing.py`` makes it, and run 400 untimed steps then ``--steps`` timed ones
on one thread at the scene's own dt unless ``--dt`` is given, particles lost below y = -0.10 m
every 40 steps. The settings alternate ``--repeat`` times, so that a busy machine hits all alike.
One JSON line per run: wall, kernel and rebuild seconds, rebuilds, mean pair-list entries per
particle, particle-steps/s, and the translational kinetic energy at the end, which must be the
same for every setting (the skin never changes the result).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

import lammps_flowing as flowing
from hopper_sim.scene.build import build


def engine(st, skin, horizon, dt):
    extra = [f"neighbor.skin={skin}", f"neighbor.horizon={horizon}", "threads=1"]
    if dt is not None:
        extra.append(f"time.dt={dt!r}")
    scene = build(flowing.scene_cfg("plastic", extra))
    eng = scene.engine
    eng.walls.active[scene.wall_ids["plate"]] = False
    idx = st["index"]
    eng.pos[idx], eng.vel[idx], eng.omega[idx] = st["pos"], st["vel"], st["omega"]
    eng.remove(np.setdiff1d(eng.alive, idx))
    eng.invalidate()
    return eng


def timed(eng, steps, block=200):
    flowing.advance(eng, 400)
    kernel0, rebuild0, builds0 = eng.time_kernel, eng.time_rebuild, eng.rebuilds
    entries, particle_steps, done = [], 0, 0
    started = time.perf_counter()
    while done < steps:
        k = min(block, steps - done)
        particle_steps += flowing.advance(eng, k)
        done += k
        entries.append(eng.pair_entries() / max(eng.alive.size, 1))
    wall = time.perf_counter() - started
    return {"wall_s": round(wall, 3), "kernel_s": round(eng.time_kernel - kernel0, 3),
            "rebuild_s": round(eng.time_rebuild - rebuild0, 3), "rebuilds": eng.rebuilds - builds0,
            "entries_per_particle": round(float(np.mean(entries)), 3),
            "largest_half_skin_mm": round(1e3 * float(eng.half_skin[eng.alive].max()), 3),
            "particle_steps_per_s": particle_steps / wall, "ke_end_J": flowing.translational_ke(eng)}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--steps", type=int, default=4000)
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--dt", type=float, default=None, help="s (default: the scene's automatic dt)")
    p.add_argument("--settings", nargs="+", default=["0.5:0", "0.3:0", "0.15:0", "0.2:20", "0.15:40",
                                                     "0.1:40", "0.2:60"])
    p.add_argument("--t-open", type=float, default=1.0)
    p.add_argument("--workdir", default=str(Path(tempfile.gettempdir()) / "hopper_sim_lammps_flowing"))
    args = p.parse_args()
    settings = []
    for s in args.settings:
        skin, _, horizon = s.partition(":")
        settings.append((float(skin), int(horizon or 0)))
    cfg = flowing.scene_cfg("plastic")
    path = flowing.cache_path(args.workdir, cfg, args.t_open)
    if not path.exists():
        flowing.make_state(cfg, args.t_open, path)
    st = flowing.load_state(path)
    for rep in range(args.repeat):
        for skin, horizon in settings:
            eng = engine(st, skin, horizon, args.dt)
            row = {"skin": skin, "horizon": horizon, "dt": eng.dt, "repeat": rep, **timed(eng, args.steps)}
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
