"""What a particle-step of the thesis hopper costs as it goes from the settled fill to flow.

    python benchmarks/flowing_cost.py [--times 0 0.5 1 3] [--threads 1] [--set KEY=VALUE ...]

The thesis case (theta = 60 deg, D = 4.5 cm, plastic, 8750 particles, seed 0) is filled and
measured at rest with its plate still in, then the plate is removed and it discharges; at each
of ``--times`` (s after the plate went) the lists are rebuilt and two figures are taken, each
twice: the force pass alone on the frozen state
(``Engine.compute_forces``, 300 passes: the rows' cost, whatever the motion) and 800 steps of
the compiled loop (forces, integration and the motion's effect on the contacts: contacts that
open, close, slide or yield). Both in ns per alive particle. Beside them the rows (list
entries per particle), the contacts among them, and how the fixed work split shares the work
between two threads (entries + particles of the chunks each thread takes, thread 0 over 1).
A first row measures the same on ``hopper-sim bench``'s bed (``--no-bench-bed``: not).

And which way the contact loop's data-dependent branches went at the last step (``branches``),
since a resting bed takes the same way at every step and a flow does not: the share of list
entries that are open contacts, of contacts (walls included) sliding at the Coulomb cap, and,
for the plastic law, of pair contacts that were loading (past their largest overlap) and
loading past yield (a power each); beside them, how many chunks' force buffers the reduction
reads per particle (the chunks' ranges of written indices, which widen as the flow mixes the
fill's numbering).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from hopper_sim.contact.laws import PL_ALPHA_MAX, PL_K_UNLOAD, PLASTIC
from hopper_sim.engine import kernel, team
from hopper_sim.engine.contacts import contact_forces
from hopper_sim.scene.config import resolve
from hopper_sim.scene.discharge import Discharge
from lammps_flowing import remove_below


def frozen_ns(eng, passes=300):
    eng.compute_forces()
    t0 = time.perf_counter()
    for _ in range(passes):
        eng.compute_forces()
    return 1e9 * (time.perf_counter() - t0) / passes / eng.alive.size


def stepping_ns(eng, steps=800):
    before, n = eng.time_kernel, eng.alive.size
    eng.run(steps)
    return 1e9 * (eng.time_kernel - before) / steps / n


def pair_overlaps(eng):
    """The alive particles' pair-list entries and each one's overlap r_i + r_j - d (> 0: the
    two touch), in the kernel's arithmetic: the census compares it with the largest overlap the
    kernel stored, and ``np.hypot`` differs from sqrt(dx^2 + dy^2) in the last bit for about
    one distance in six."""
    start, partner = eng.nb[0], eng.nb[1]
    alive = eng.alive
    owner = np.repeat(alive, start[alive + 1] - start[alive])
    entry = np.concatenate([np.arange(start[i], start[i + 1]) for i in alive]) if alive.size else []
    j = partner[entry]
    dx, dy = (eng.pos[j] - eng.pos[owner]).T
    return entry, eng.radius[owner] + eng.radius[j] - np.sqrt(dx * dx + dy * dy)


def rows(eng):
    """(list entries, touching pairs among them) per alive particle, and per chunk the entries."""
    start, alive = eng.nb[0], eng.alive
    per_particle = start[alive + 1] - start[alive]
    touching = np.count_nonzero(pair_overlaps(eng)[1] > 0.0)
    n, c = alive.size, eng.chunks
    work = [int(per_particle[k * n // c:(k + 1) * n // c].sum()) + (k + 1) * n // c - k * n // c
            for k in range(c)]
    return per_particle.sum() / n, touching / n, work


def branches(eng):
    """Shares of the ways the contact loop's branches went at the state's last force pass (see
    the module's docstring); the loading shares are None unless the law is plastic."""
    hist, alive = eng.nb[3], eng.alive
    entry, alpha = pair_overlaps(eng)
    touching = alpha > 0.0
    contacts = contact_forces(eng)  # the kernel's own laws: |F_t| = mu F_n where a contact slides
    mu = np.where(contacts["j"] >= 0, eng.prm[kernel.MU_PP], eng.prm[kernel.MU_PW])
    cap = mu * contacts["fn"]
    sliding = (cap > 0.0) & (np.abs(contacts["ft"]) >= (1.0 - 1e-9) * cap)
    out = {"open_share": round(1.0 - touching.mean(), 3) if touching.size else None,
           "sliding_share": round(sliding.mean(), 4) if sliding.size else None,
           "loading_share": None, "past_yield_share": None}
    if eng.iprm[kernel.NORMAL_MODEL] == PLASTIC and touching.any():
        e = entry[touching]
        # after a pass a loading contact holds its overlap as the largest one
        loading = hist[e, PL_ALPHA_MAX] == alpha[touching]
        out["loading_share"] = round(loading.mean(), 4)
        out["past_yield_share"] = round((loading & (hist[e, PL_K_UNLOAD] > 0.0)).mean(), 4)
    covered = np.zeros(eng.n, int)  # ftouch as the last step's force pass left it
    for lo, hi in eng.ftouch:
        covered[lo:hi + 1] += 1
    out["buffers_per_particle"] = round(covered[alive].mean(), 3)
    return out


def two_thread_share(work):
    """The first of two workers' share over the second's: each takes a run of neighbouring
    chunks, as even as the chunk count allows (``team.blocks``)."""
    owner = team.blocks(len(work), 2)
    first = sum(w for w, o in zip(work, owner) if o == 0)
    return first / (sum(work) - first)


def row(label, eng):
    entries, touching, work = rows(eng)
    print(json.dumps({"state": label, "alive": int(eng.alive.size),
                      "entries_per_particle": round(entries, 3),
                      "touching_per_particle": round(touching, 3),
                      "frozen_pass_ns": [round(frozen_ns(eng), 1) for _ in range(2)],
                      "step_ns": [round(stepping_ns(eng), 1) for _ in range(2)],
                      "two_thread_work_ratio": round(two_thread_share(work), 3),
                      **branches(eng)}), flush=True)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--times", nargs="+", type=float, default=[0.0, 0.5, 1.0, 3.0])
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--no-bench-bed", action="store_true", help="leave out the bench bed's row")
    args = p.parse_args()
    if not args.no_bench_bed:
        from hopper_sim.bench import bed
        row("bench bed", bed(8750, threads=args.threads))
    cfg = resolve({}, ["hopper.angle=60", "hopper.opening=0.045", "output.frames_per_second=0",
                       f"threads={args.threads}", *args.set])
    run = Discharge(cfg, progress=False)
    eng = run.eng
    plate = run.scene.wall_ids["plate"]
    eng.walls.active[plate] = True  # back in: the settled fill at rest
    eng.invalidate()
    row("settled, plate in", eng)
    eng.walls.active[plate] = False
    eng.invalidate()
    opened = eng.t  # the plate goes now, after the steps taken at rest
    y_exit = -cfg["empty"]["exit_margin"]
    for t in sorted(args.times):
        while eng.t - opened < t:
            eng.run(40)
            remove_below(eng, y_exit)
        eng.rebuild()
        row(f"t = {eng.t - opened:.3f} s", eng)


if __name__ == "__main__":
    main()
