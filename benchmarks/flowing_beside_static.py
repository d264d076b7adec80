"""The compiled steps of the flowing thesis hopper beside the static bench bed, in one process.

    python benchmarks/flowing_beside_static.py [--times 1 4 7] [--dts auto 2e-5] [--blocks 10]

Why a whole run goes slower than ``hopper-sim bench``: the bench's settled bed (8750 particles,
plastic, dt = 2e-5 s) and the thesis hopper (60 deg, 4.5 cm, plastic) at ``--times`` s after its
plate went, each at each of ``--dts`` (``auto``: the scene's own dt), are timed in blocks of
``--steps`` steps taken in turn (the order reversed every block), on one thread, so that all of
them see the same phases of a machine whose speed swings. Prints the compiled steps' ns per
alive particle-step (``Engine.time_kernel``: forces, integration, nothing of the rebuilds), the
rebuilds' ns on the same scale, and steps per rebuild; medians over the blocks. Particles that
leave (below the exit margin) are removed between blocks, as a run does. The flowing states are
made once (fill and discharge, a minute or two each) and cached in ``--workdir`` (the folder
of ``lammps_flowing.py`` and ``rebuild.py``, which share the t = 1 s state).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numba
import numpy as np

from lammps_flowing import cache_path, load_state, make_state, our_engine, remove_below, scene_cfg
from hopper_sim.bench import BED_DT, bed


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--times", nargs="+", type=float, default=[1.0, 4.0, 7.0])
    p.add_argument("--dts", nargs="+", default=["auto", "2e-5"])
    p.add_argument("--blocks", type=int, default=10)
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--workdir", default=str(Path(tempfile.gettempdir()) / "hopper_sim_lammps_flowing"))
    args = p.parse_args()
    numba.set_num_threads(1)
    engines = {"static bench bed": (bed(8750, "plastic", 0.5, BED_DT, threads=1), -np.inf)}
    y_exit = -scene_cfg("plastic")["empty"]["exit_margin"]
    for t in args.times:
        path = cache_path(args.workdir, scene_cfg("plastic"), t)
        if not path.exists():
            make_state(scene_cfg("plastic", ["threads=1"]), t, path)
        state = load_state(path)
        for dt in args.dts:
            scene_dt = argparse.Namespace(model="plastic", dt=None if dt == "auto" else float(dt), set=[])
            engines[f"flowing t = {t:g} s, dt {dt}"] = (our_engine(scene_dt, state), y_exit)
    numba.set_num_threads(1)
    kernel_ns = {k: [] for k in engines}
    rebuild_ns = {k: [] for k in engines}
    rebuilds = dict.fromkeys(engines, 0)
    for eng, _ in engines.values():
        eng.run(20)
    items = list(engines.items())
    for b in range(args.blocks):
        for name, (eng, y_exit) in (items if b % 2 == 0 else items[::-1]):
            remove_below(eng, y_exit)
            scale = 1e9 / (args.steps * eng.alive.size)
            k0, r0, n0 = eng.time_kernel, eng.time_rebuild, eng.rebuilds
            eng.run(args.steps)
            kernel_ns[name].append((eng.time_kernel - k0) * scale)
            rebuild_ns[name].append((eng.time_rebuild - r0) * scale)
            rebuilds[name] += eng.rebuilds - n0
    base = np.median(kernel_ns["static bench bed"])
    print(f"{'state':>26} {'dt s':>9} {'kernel ns':>10} {'/ static':>8} {'rebuild ns':>10} {'steps/rebuild':>13}")
    for name, (eng, _) in engines.items():
        k = np.median(kernel_ns[name])
        per = args.blocks * args.steps / rebuilds[name] if rebuilds[name] else float("inf")
        print(f"{name.split(', dt')[0]:>26} {eng.dt:9.3g} {k:10.2f} {k / base:8.3f} "
              f"{np.median(rebuild_ns[name]):10.2f} {per:13.1f}")


if __name__ == "__main__":
    main()
