"""Our kernel and LAMMPS on the same FLOWING hopper, same dt, same steps, one core each.

    python benchmarks/lammps_flowing.py [--steps 20000] [--dt 2e-5] [--warmup 2000]
        [--workdir DIR] [--lmp lmp] [--params .../params.lmp] [--walls prism] [--refresh]
        [--model plastic|restitution] [--set KEY=VALUE ...] [--smoke]

1. The flowing state, made by hopper_sim: the thesis scene (theta = 60 deg, D = 4.5 cm, 8750
   particles, mu = 0.5; plastic, or with --model restitution the law class of LAMMPS' input:
   Hertz, damping ~ sqrt(m* dF/dalpha) at e = 0.7, Mindlin) is filled, the plate goes, and the
   discharge runs to ``--t-open`` (1.0 s) after it, particles leaving 2 cm below the outlet as
   in a run. The state of the particles left (positions, velocities, spins, radii, masses) is
   cached in ``<workdir>/flowing_<scene hash>_t<t-open>.npz`` (workdir: the system's temp
   folder unless given) so that repeated runs skip this part.
2. Both codes start from that state (no contact history in either) and run ``--warmup`` steps
   (untimed: numba's compilation for us, the same stretch of flow for both), then ``--steps``
   timed steps at ``--dt``, particles lost at y = -0.10 m (the bottom of LAMMPS' box; we remove
   them every 40 steps):
   - LAMMPS (Debian's 29 Sep 2021 build: apt-get install lammps), OMP_NUM_THREADS=1, one MPI
     rank: the input is benchmarks/lammps/in.hopper_bench started from a data file
     (its 'init data' branch) with the prism walls (-var walls prism) and the contact law of that
     folder's params.lmp (pair_style granular: Hertz with explicit kn, Tsuji damping, Mindlin
     tangential history, limit_damping; the same law at the walls). Adapted: the data file is
     ours (each atom's mass set explicitly, spins included), the half-width, warm-up steps and dt
     are variables. N is the mean of the counts at the start and end of the timed run (as
     in.hopper_bench says), particle-steps/s = N x steps / 'Loop time'.
   - hopper_sim: the scene's engine (build() with time.dt = --dt and threads = 1: its walls
     without the plate, its contact law, skin and settings) with the cached state written into
     it. The timed loop is ``eng.run(40)`` then the removals, wall time of the whole loop;
     particle-steps/s = sum over chunks of (alive particles x 40) / wall time.
With --lammps-own-state, LAMMPS is also timed on its own t = 1.0 s state made by the reference
inputs unchanged (in.hopper_prism then in.hopper_bench -var walls prism), the reference inputs' own path:
starting LAMMPS' elastic Hertz law from our plastic state releases the elastic energy of the
plastic overlaps (its kinetic energy triples in the warm-up), its own state has no such transient.
Prints the state's line, one JSON line per code (particles at the start and end of the timed run
and their mean, steps, dt, wall_s, particle_steps_per_s, neighbour-list builds, skin, translational
kinetic energy at both ends as a check that both ran the same flow; also the CPU time, LAMMPS'
'Loop time' x its '% CPU use' and our process time, which a busy machine inflates less), then
the ratios ours / LAMMPS (of the medians with --repeat: the codes alternate, each repeat from the
same state), on wall time and on CPU time.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from common import (LAMMPS_INPUTS, LMP_ENV, SMOKE_HELP, SMOKE_SCENE, cache_path, load_state, make_state,
                    remove_below, scene_cfg)

from hopper_sim.scene.build import build

Y_LOST = -0.10   # the bottom of the LAMMPS box (in.hopper_prism): atoms below it are lost
CHUNK = 40       # our steps between removals

# in.hopper_bench, 'init data' branch, with the half-width (hw), warm-up (nwarm) and dt as variables.
LMP_INPUT = """variable        theta index 60
variable        D index 0.045
variable        hw index 0.215
variable        nsteps index 20000
variable        nwarm index 2000
variable        dt index 2e-5
variable        dfile index flow.data
include         params.lmp
units           si
dimension       2
atom_style      sphere
boundary        f f p
newton          on
read_data       ${dfile}
include         masses.in
pair_style      granular
pair_coeff      * * ${cpair}
variable        s equal sin(${theta}*PI/180)
variable        c equal cos(${theta}*PI/180)
variable        hD equal 0.5*${D}
comm_modify     vel yes
fix             wx all wall/gran granular ${cwall} xplane -${hw} ${hw}
variable        walls index planeunion   # planeunion (as in.hopper) | prism (as in.hopper_prism)
variable        h equal (${hw}-${hD})*tan(${theta}*PI/180)
variable        xyt equal ${hw}-${hD}
variable        lxlo equal -${hD}-0.03
variable        rxhi equal ${hD}+0.03
if "${walls} == prism" then &
  "region lwall prism ${lxlo} -${hD} 0 ${h} -0.5 0.5 -${xyt} 0 0 side out units box" &
  "region rwall prism ${hD} ${rxhi} 0 ${h} -0.5 0.5 ${xyt} 0 0 side out units box" &
  "fix whL all wall/gran/region granular ${cwall} region lwall" &
  "fix whR all wall/gran/region granular ${cwall} region rwall" &
else &
  "region wL plane -${hD} 0 0  ${s} ${c} 0 units box" &
  "region wR plane  ${hD} 0 0 -${s} ${c} 0 units box" &
  "region funnel intersect 2 wL wR" &
  "region below block INF INF INF 0.0 INF INF units box" &
  "region hopper union 2 funnel below" &
  "fix wh all wall/gran/region granular ${cwall} region hopper"
fix             g all gravity 9.81 vector 0 -1 0
fix             nve all nve/sphere
fix             e2d all enforce2d
neighbor        ${skin} bin
neigh_modify    delay 0 every 1 check yes
timestep        ${dt}
region          abv block INF INF 0.0 INF INF INF units box
variable        nabove equal count(all,abv)
thermo_style    custom step time atoms v_nabove ke cpu
thermo_modify   lost ignore norm no
thermo          1000
run             ${nwarm}
print           "BENCH_START atoms=$(atoms) nsteps=${nsteps}"
run             ${nsteps}
print           "BENCH_END atoms=$(atoms)"
"""


# LAMMPS ------------------------------------------------------------------------------------
def write_data(folder, st, half_width):
    """The state as a LAMMPS data file (atom_style sphere, with velocities and spins) and the
    per-atom masses (how LAMMPS turns a 2d density into a mass has changed between versions)."""
    pos, vel, om, r, m = st["pos"], st["vel"], st["omega"], st["radius"], st["mass"]
    n = r.size
    assert np.all(np.abs(pos[:, 0]) < half_width) and np.all(pos[:, 1] > Y_LOST)
    rho = m / (4.0 / 3.0 * math.pi * r**3)  # masses are set exactly in masses.in
    lines = ["hopper_sim flowing hopper", "", f"{n} atoms", "1 atom types", "",
             f"{-half_width:.9g} {half_width:.9g} xlo xhi",
             f"{Y_LOST:.9g} {max(1.5, float(pos[:, 1].max()) + 0.1):.9g} ylo yhi",
             "-0.005 0.005 zlo zhi", "", "Atoms # sphere", ""]
    lines += [f"{k} 1 {2 * r[k - 1]:.17g} {rho[k - 1]:.9g} {pos[k - 1, 0]:.17g} {pos[k - 1, 1]:.17g} 0.0"
              for k in range(1, n + 1)]
    lines += ["", "Velocities", ""]
    lines += [f"{k} {vel[k - 1, 0]:.17g} {vel[k - 1, 1]:.17g} 0.0 0.0 0.0 {om[k - 1]:.17g}"
              for k in range(1, n + 1)]
    (folder / "flow.data").write_text("\n".join(lines) + "\n")
    (folder / "masses.in").write_text("".join(f"set atom {k} mass {m[k - 1]:.17g}\n" for k in range(1, n + 1)))


def parse_bench(log, out, code, dt, skin):
    """The timed run of an in.hopper_bench-style log: 'Loop time' of the last run, the atom counts
    printed at BENCH_START / BENCH_END, neighbour builds, translational KE at both ends."""
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", log)
    start = re.search(r"BENCH_START atoms=(\d+)", log)
    end = re.search(r"BENCH_END atoms=(\d+)", log)
    if out.returncode or not (loops and start and end):
        raise SystemExit(f"LAMMPS failed (rc {out.returncode}):\n{log[-3000:]}\n{out.stdout[-2000:]}\n"
                         f"{out.stderr[-2000:]}")
    wall, procs, steps = float(loops[-1][0]), int(loops[-1][1]), int(loops[-1][2])
    cpu_use = re.findall(r"([0-9.]+)% CPU use", log)
    cpu = wall * float(cpu_use[-1]) / 100 if cpu_use else math.nan
    n0, n1 = int(start.group(1)), int(end.group(1))
    builds = re.findall(r"Neighbor list builds = (\d+)", log)
    version = re.search(r"LAMMPS \(([^)]*)\)", log)
    n_mean = 0.5 * (n0 + n1)
    # Thermo rows of the timed run (step time atoms nabove ke cpu): translational KE at its ends.
    rows = [ln.split() for ln in log[start.end():].split("Loop time")[0].splitlines()]
    rows = [r for r in rows if len(r) == 6 and r[0].isdigit()]
    return {"code": code, "version": version.group(1) if version else None, "procs": procs, "omp_threads": 1,
            "particles_start": n0, "particles_end": n1, "particles_mean": n_mean, "steps": steps,
            "dt": dt, "wall_s": wall, "particle_steps_per_s": n_mean * steps / wall,
            "cpu_s": cpu, "particle_steps_per_cpu_s": n_mean * steps / cpu, "neighbor_builds": int(builds[-1]) if builds else None, "skin_m": skin,
            "ke_start_J": float(rows[0][4]), "ke_end_J": float(rows[-1][4])}


def run_lammps(args, cfg, st):
    theta, D = cfg["hopper"]["angle"], cfg["hopper"]["opening"]
    hw = cfg["container"]["width"] / 2
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        write_data(tmp, st, hw)
        params = Path(args.params) if args.params else LAMMPS_INPUTS / "params.lmp"
        (tmp / "params.lmp").write_text(params.read_text())
        (tmp / "in.flow").write_text(LMP_INPUT)
        cmd = [args.lmp, "-in", "in.flow", "-log", "log.flow", "-screen", "none",
               "-var", "walls", args.walls, "-var", "theta", f"{theta:g}", "-var", "D", f"{D:g}",
               "-var", "hw", f"{hw:g}", "-var", "nsteps", str(args.steps), "-var", "nwarm", str(args.warmup),
               "-var", "dt", f"{args.dt:g}"]
        out = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, env=LMP_ENV)
        log = (tmp / "log.flow").read_text() if (tmp / "log.flow").exists() else ""
        if args.keep_lammps:
            shutil.copytree(tmp, Path(args.workdir) / "lammps_flowing", dirs_exist_ok=True)
    return parse_bench(log, out, f"LAMMPS pair granular ({args.walls} walls), from our state", args.dt, 0.001)


def run_lammps_own(args, cfg):
    """Cross-check: LAMMPS on ITS OWN t = 1.0 s state, the reference inputs unchanged: in.hopper_prism
    (fill 1.5 s, discharge 1.0 s: -var tdis 1.0; its restart cached in workdir), then in.hopper_bench
    with the prism walls from that restart (2000 warm-up steps, dt 2e-5 s, fixed in that input)."""
    ref = Path(args.reference)
    theta, D = f"{cfg['hopper']['angle']:g}", f"{cfg['hopper']['opening']:g}"
    base = Path(args.workdir) / "lammps_own"
    run = base / "run"  # the inputs include ../params.lmp
    run.mkdir(parents=True, exist_ok=True)
    shutil.copy(ref / "params.lmp", base / "params.lmp")
    restart = f"hopper_prism_{theta}_{D}_t1.0.restart"
    if not (run / restart).exists():  # made once; delete <workdir>/lammps_own to remake it
        out = subprocess.run([args.lmp, "-in", str(ref / "in.hopper_prism"), "-var", "theta", theta, "-var", "D", D,
                              "-var", "tdis", "1.0", "-log", f"log.hopper_prism_{theta}_{D}", "-screen", "none"],
                             cwd=run, capture_output=True, text=True, env=LMP_ENV)
        if out.returncode or not (run / restart).exists():
            raise SystemExit(f"in.hopper_prism failed (rc {out.returncode}): see {run}")
    out = subprocess.run([args.lmp, "-in", str(ref / "in.hopper_bench"), "-var", "walls", "prism",
                          "-var", "rfile", restart, "-var", "theta", theta, "-var", "D", D,
                          "-var", "nsteps", str(args.steps), "-log", "log.bench_flow_prism_1", "-screen", "none"],
                         cwd=run, capture_output=True, text=True, env=LMP_ENV)
    log = (run / "log.bench_flow_prism_1").read_text() if (run / "log.bench_flow_prism_1").exists() else ""
    return parse_bench(log, out, "LAMMPS pair granular (prism walls), own state (reference inputs)", 2e-5, 0.001)


# hopper_sim --------------------------------------------------------------------------------
def our_engine(args, st, threads=1):
    """The scene's engine at the benchmark's dt (``args.dt``; None: the scene's own), on one
    thread unless asked, with the cached state written in."""
    dt = "null" if args.dt is None else repr(args.dt)
    scene = build(scene_cfg(args.model, [*args.scene, f"time.dt={dt}", f"threads={threads}", *args.set]))
    eng = scene.engine
    eng.walls.active[scene.wall_ids["plate"]] = False
    idx = st["index"]
    if eng.n != int(st["n_fill"]) or not np.array_equal(eng.radius[idx], st["radius"]):
        raise SystemExit("the cached state is not this scene's (radii differ): rerun with --refresh")
    if not np.allclose(eng.mass[idx], st["mass"], rtol=1e-12, atol=0):
        raise SystemExit("the cached masses differ from the scene's: rerun with --refresh")
    eng.pos[idx], eng.vel[idx], eng.omega[idx] = st["pos"], st["vel"], st["omega"]
    gone = np.setdiff1d(eng.alive, idx)
    if gone.size:
        eng.remove(gone)
    eng.invalidate()
    return eng


def advance(eng, steps):
    """Run ``steps`` in chunks of CHUNK, removing particles below Y_LOST; returns particle-steps."""
    done = particle_steps = 0
    while done < steps:
        k = min(CHUNK, steps - done)
        particle_steps += eng.alive.size * k
        eng.run(k)
        done += k
        remove_below(eng, Y_LOST)
    return particle_steps


def translational_ke(eng):
    a = eng.alive
    return float(0.5 * np.sum(eng.mass[a] * np.sum(eng.vel[a] ** 2, axis=1)))


def run_ours(args, st):
    eng = our_engine(args, st)
    assert eng.dt == args.dt and eng.threads == 1
    advance(eng, max(args.warmup, 1))
    n0, builds0, ke0 = int(eng.alive.size), eng.rebuilds, translational_ke(eng)
    c0, t0 = time.process_time(), time.perf_counter()
    ps = advance(eng, args.steps)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"code": f"hopper_sim ({args.model}, mu = 0.5)", "threads": eng.threads,
            "particles_start": n0, "particles_end": int(eng.alive.size), "particles_mean": ps / args.steps,
            "steps": args.steps, "dt": eng.dt, "wall_s": wall, "particle_steps_per_s": ps / wall,
            "cpu_s": cpu, "particle_steps_per_cpu_s": ps / cpu, "neighbor_builds": eng.rebuilds - builds0, "skin_m": eng.skin,
            "skin_horizon_steps": eng.skin_horizon, "pair_entries_per_particle": eng.pair_entries() / eng.alive.size,
            "ke_start_J": ke0, "ke_end_J": translational_ke(eng)}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--steps", type=int, default=20000, help="timed steps")
    p.add_argument("--dt", type=float, default=2e-5, help="time step of both codes, s")
    p.add_argument("--warmup", type=int, default=2000, help="untimed steps before the timed ones (both codes)")
    p.add_argument("--t-open", type=float, default=1.0, help="state: s after the plate went")
    p.add_argument("--workdir", default=str(Path(tempfile.gettempdir()) / "hopper_sim_lammps_flowing"),
                   help="where the flowing state is cached")
    p.add_argument("--refresh", action="store_true", help="remake our cached state (not LAMMPS' own: delete <workdir>/lammps_own for that)")
    p.add_argument("--lmp", default="lmp", help="LAMMPS binary")
    p.add_argument("--params", default=None,
                   help="LAMMPS params.lmp (default: benchmarks/lammps/params.lmp)")
    p.add_argument("--walls", default="prism", choices=("prism", "planeunion"), help="LAMMPS hopper walls")
    p.add_argument("--lammps-own-state", action="store_true",
                   help="also time LAMMPS on its own t = 1.0 s state with the reference inputs (about 5 min more "
                        "the first time; dt 2e-5 s and 2000 warm-up steps fixed there)")
    p.add_argument("--reference", default=str(LAMMPS_INPUTS), help="folder of in.hopper_prism, in.hopper_bench, params.lmp")
    p.add_argument("--keep-lammps", action="store_true", help="copy LAMMPS' folder (input, data, log) to workdir")
    p.add_argument("--repeat", type=int, default=1,
                   help="time each code this many times, alternating; ratios of the medians")
    p.add_argument("--model", default="plastic", choices=("plastic", "restitution"),
                   help="our normal law, for the state and the timed run: plastic (the thesis' Thornton & "
                        "Ning) or restitution (Hertz + Tsuji-type damping at e = 0.7 and Mindlin, the law "
                        "class LAMMPS runs here; no plastic overlaps for it to release)")
    p.add_argument("--skip-lammps", action="store_true")
    p.add_argument("--skip-ours", action="store_true")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="scene override for our timed engine only, e.g. neighbor.skin=0.5 (repeatable)")
    p.add_argument("--smoke", action="store_true",
                   help=SMOKE_HELP + " (200 particles in a 10 cm box, 40 + 40 steps from 0.05 s after the plate went)")
    args = p.parse_args()
    args.scene = []
    if args.smoke:
        args.scene, args.t_open, args.steps, args.warmup = SMOKE_SCENE, 0.05, 40, 40
    if args.steps < 1 or args.warmup < 0 or not args.dt > 0 or args.repeat < 1:
        p.error("need --steps >= 1, --warmup >= 0, --dt > 0, --repeat >= 1")

    cfg = scene_cfg(args.model, args.scene)
    path = cache_path(args.workdir, cfg, args.t_open)
    if args.refresh or not path.exists():
        make_state(cfg, args.t_open, path)
    st = load_state(path)
    print(json.dumps({"state": str(path), "particles": int(st["radius"].size), "of": int(st["n_fill"]),
                      "t_since_open_s": float(st["t_since_open"]), "made_with_dt": float(st["dt_scene"]),
                      "made_in_wall_s": float(st["wall_s"])}), flush=True)
    runs = {"lammps": [], "lammps_own": [], "ours": []}
    have_lmp = shutil.which(args.lmp) is not None
    if not args.skip_lammps and not have_lmp:
        print(json.dumps({"code": "LAMMPS", "note": f"{args.lmp} not found"}), flush=True)
    for rep in range(args.repeat):  # alternate the codes, so that a busy machine hits both alike
        todo = []
        if not args.skip_lammps and have_lmp:
            todo.append(("lammps", lambda: run_lammps(args, cfg, st)))
            if args.lammps_own_state:
                todo.append(("lammps_own", lambda: run_lammps_own(args, cfg)))
        if not args.skip_ours:
            todo.append(("ours", lambda: run_ours(args, st)))
        for key, fn in todo:
            runs[key].append(fn())
            print(json.dumps({**runs[key][-1], "repeat": rep}), flush=True)
    if runs["ours"] and runs["lammps"]:
        def med(key, what):
            return float(np.median([r[what] for r in runs[key]]))
        summary = {"repeats": args.repeat}
        for what in ("particle_steps_per_s", "particle_steps_per_cpu_s"):
            tag = "" if what == "particle_steps_per_s" else "_cpu"
            summary[f"ratio_ours_over_lammps{tag}"] = med("ours", what) / med("lammps", what)
            if runs["lammps_own"]:
                summary[f"ratio_ours_over_lammps_own_state{tag}"] = med("ours", what) / med("lammps_own", what)
        if args.repeat > 1:
            def best(key):
                return max(r["particle_steps_per_s"] for r in runs[key])
            summary["median_particle_steps_per_s"] = {k: med(k, "particle_steps_per_s") for k in runs if runs[k]}
            summary["best_particle_steps_per_s"] = {k: best(k) for k in runs if runs[k]}
            summary["ratio_ours_over_lammps_best"] = best("ours") / best("lammps")
            if runs["lammps_own"]:
                summary["ratio_ours_over_lammps_own_state_best"] = best("ours") / best("lammps_own")
        print(json.dumps(summary))


if __name__ == "__main__":
    main()
