"""What a step costs beyond its particles: one parallel region a call against a loop per phase.

    python benchmarks/step_overhead.py                 # beds of 10, 50, 200 particles; 1 and 2 threads
    python benchmarks/step_overhead.py --no-quick-run  # without the quick preset's discharge
    python benchmarks/step_overhead.py --oversubscribed  # two 2-thread runs at once instead

A velocity Verlet step of ``kernel.advance`` starts two parallel loops (the force pass, then its
reduction); ``kernel.advance_team`` keeps the threads in one parallel region for the whole call,
its workers meeting at barriers. On beds so small that the particles cost little, the time of a
step is mostly that fixed cost. Each bed (the settled box of ``hopper-sim bench``'s bed, cut to
its lowest n particles) runs 20 000 steps in calls of 400 with the team and without, in turn,
twice, and prints microseconds per step; every pair must end in the same state.

Then (unless ``--no-quick-run``) the default preset's 15 deg / 3.3 cm discharge (1500 particles,
25 cm, one thread, no frames) runs whole, with the team and without, twice each in turn: its
kernel seconds show what the fixed cost is worth in a campaign of small scenes.

``--oversubscribed`` runs instead two processes of 2 threads at once on a settled bed of 2000
particles (``hopper-sim bench``'s box), four threads on a 2-core machine, with the team and
without, then one such process alone: a team's barrier yields the core after a short spin,
where a parallel loop's threads spin on.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np

from hopper_sim.engine.simulation import Engine


def per_step_us(eng, steps=20000, per_call=400):
    eng.run(per_call)  # warm: compiled, lists built
    t0 = time.perf_counter()
    for _ in range(steps // per_call):
        eng.run(per_call)
    return 1e6 * (time.perf_counter() - t0) / steps


def small_beds(sizes, threads, rounds=2):
    from hopper_sim.bench import bed
    base = bed(200, threads=1, settle_time=1.5)
    order = np.argsort(base.pos[:, 1])  # the lowest n: a bed, not a cloud
    for n in sizes:
        keep = order[:n]
        for th in threads:
            result = {"particles": n, "threads": th}
            for r in range(rounds):
                states = []
                for use_team in (True, False):
                    eng = Engine(base.pos[keep], base.radius[keep], base.contact, walls=base.walls,
                                 dt=base.dt, threads=th, skin=base.skin)
                    eng.team = use_team
                    result.setdefault("team_us" if use_team else "loops_us", []).append(
                        round(per_step_us(eng), 2))
                    states.append(np.concatenate([eng.pos.ravel(), eng.vel.ravel()]))
                assert np.array_equal(states[0], states[1]), "the team changed the result"
            print(json.dumps(result), flush=True)


def quick_run(rounds=2):
    from hopper_sim.scene import config as scene_config
    from hopper_sim.scene.discharge import run_discharge
    original = Engine.run
    choice = {}

    def run(self, n):
        self.team = self.team and choice["team"]
        return original(self, n)

    Engine.run = run
    try:
        for _ in range(rounds):
            for use_team in (True, False):
                choice["team"] = use_team
                cfg = scene_config.resolve({}, ["container.width=0.25", "container.height=0.5",
                                                "particles.count=1500", "hopper.angle=15",
                                                "hopper.opening=0.033", "threads=1",
                                                "output.frames_per_second=0"])
                rec = run_discharge(cfg, progress=False)
                print(json.dumps({"quick 15/3.3cm": True, "team": use_team, "steps": rec.steps,
                                  "kernel_s": round(rec.phase_seconds["kernel"], 2),
                                  "wall_s": round(rec.wall_time, 2),
                                  "empty_time_s": rec.empty_time}), flush=True)
    finally:
        Engine.run = original


def bed_child(use_team, threads=2, calls=3, steps=2000):
    """One process's figures for ``--oversubscribed``: M particle-steps/s of each call."""
    from hopper_sim.bench import bed
    eng = bed(2000, threads=threads, settle_time=1.0)
    eng.team = use_team
    eng.run(200)
    rates = []
    for _ in range(calls):
        t0 = time.perf_counter()
        eng.run(steps)
        rates.append(round(eng.alive.size * steps / (time.perf_counter() - t0) / 1e6, 2))
    print(json.dumps({"team": use_team, "threads": threads, "M_particle_steps_per_s": rates,
                      "team_kept": eng.team}), flush=True)


def oversubscribed(rounds=2):
    def launch(use_team):
        return subprocess.Popen([sys.executable, __file__, "--child", "team" if use_team else "loops"],
                                stdout=subprocess.PIPE, text=True)
    for _ in range(rounds):
        for use_team in (True, False):
            pair = [launch(use_team), launch(use_team)]
            for proc in pair:
                out, _ = proc.communicate()
                print("two at once:", out.strip(), flush=True)
    for use_team in (True, False):
        out, _ = launch(use_team).communicate()
        print("alone:", out.strip(), flush=True)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--sizes", nargs="+", type=int, default=[10, 50, 200])
    p.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    p.add_argument("--no-quick-run", action="store_true")
    p.add_argument("--oversubscribed", action="store_true")
    p.add_argument("--child", choices=["team", "loops"], help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        return bed_child(args.child == "team")
    if args.oversubscribed:
        return oversubscribed()
    small_beds(args.sizes, args.threads)
    if not args.no_quick_run:
        quick_run()


if __name__ == "__main__":
    main()
