"""Our kernel and LAMMPS' GRANULAR package on the same settled bed, same dt, one core each.

    python benchmarks/lammps_side_by_side.py [--particles 8750] [--steps 20000] [--lmp lmp]
        [--lammps-pair granular hertz/history] [--repeat N] [--concurrent] [--smoke]

Needs LAMMPS on the PATH (Debian: apt-get install lammps). The bed is settled by hopper_sim,
written as a LAMMPS data file, and
run by both codes from the same positions (each atom's mass set explicitly to its sphere's), 2D
(fix enforce2d), skin 1 mm. LAMMPS with, per --lammps-pair (one run each, in the order given):
- granular (default): pair_style granular hertz/material + tsuji damping + mindlin tangential
  history, as in the reference inputs (benchmarks/lammps);
- hertz/history: pair_style gran/hertz/history (the classic style the static-bed target is
  stated against), with parameters mapped from our elastic material (see HERTZ_HISTORY_INPUT).
Prints one JSON line per code (with --repeat N, N of each, the codes alternating), then one with
the ratios ours / LAMMPS (of the medians). With --concurrent each LAMMPS run has one of ours
beside it on the other core (the machine's speed swings, by up to ±20 % within an hour here,
then hit both alike) and each ratio is the median over such pairs of ours over the LAMMPS run
it shared the machine with.
"""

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
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from common import LMP_ENV, SMOKE_HELP

from hopper_sim import materials as mat
from hopper_sim.bench import bed
from hopper_sim.collide import collide
from hopper_sim.engine.simulation import particle_mass_inertia

# The same bed, integrator and run in both inputs; only the contact law differs.
LMP_HEAD = """units si
dimension 2
atom_style sphere
boundary f f p
comm_modify vel yes
read_data bed.data
include masses.in
"""
LMP_TAIL = """fix 1 all nve/sphere
fix 2 all gravity 9.81 vector 0 -1 0
fix 3 all enforce2d
timestep {dt}
thermo 1000
run 200
run {steps}
"""

LMP_INPUT = LMP_HEAD + """pair_style granular
pair_coeff * * hertz/material {E} {e} {nu} tangential mindlin NULL 1.0 {mu} damping tsuji
neighbor 0.001 bin
neigh_modify delay 0 every 1 check yes
fix walls all wall/gran granular hertz/material {E} {e} {nu} tangential mindlin NULL 1.0 {mu} damping tsuji xplane 0.0 {W}
fix floor all wall/gran granular hertz/material {E} {e} {nu} tangential mindlin NULL 1.0 {mu} damping tsuji yplane 0.0 NULL
""" + LMP_TAIL

# pair_style gran/hertz/history Kn Kt gamma_n gamma_t xmu dampflag, mapped from our elastic law:
#   F_n (LAMMPS)  = sqrt(R* d) (Kn d - m* gamma_n v_n)        F_n (ours) = k_n d^3/2 + beta d v_n,
#   F_t (LAMMPS)  = -sqrt(R* d) Kt xi, |F_t| <= xmu F_n        k_n = 4/3 E* sqrt(R*),
#   F_t (ours)    = -k_t xi, k_t = kt_ratio 3/2 k_n sqrt(d),    kt_ratio = (1-nu)/(1-nu/2).
# - Kn = 4/3 E*: the same Hertz spring, exactly (E* particle-particle, or particle-wall for the wall
#   fix: our walls are rigid, E*_pw = E/(1-nu^2), and LAMMPS takes R* = r, m* = m at a wall);
# - Kt = 2 kt_ratio E*: the same Mindlin spring k_t = 2 kt_ratio E* sqrt(R* d) (= 8 G* at equal
#   materials), exactly;
# - xmu = our mu (friction.particle / friction.wall);
# - gamma_t = 0, dampflag = 0: our tangential force has no dashpot;
# - gamma_n: the dashpots differ in form (LAMMPS m* gamma_n sqrt(R* d) v, ours beta d v), so no
#   constant maps one onto the other; gamma_n is chosen so that a head-on impact at 0.5 m/s of two
#   6.02 mm spheres (our calibration pair) has our restitution (0.7), and the wall's gamma_n so that
#   a 6.02 mm sphere hitting the wall at 0.5 m/s has the restitution our law gives it;
# - limit_damping: no attractive normal force, as our law clamps F_n at zero.
HERTZ_HISTORY_INPUT = LMP_HEAD + """pair_style gran/hertz/history {kn} {kt} {gn} 0.0 {mu} 0 limit_damping
pair_coeff * *
neighbor 0.001 bin
neigh_modify delay 0 every 1 check yes
fix walls all wall/gran hertz/history {kn_w} {kt_w} {gn_w} 0.0 {mu_w} 0 limit_damping xplane 0.0 {W}
fix floor all wall/gran hertz/history {kn_w} {kt_w} {gn_w} 0.0 {mu_w} 0 limit_damping yplane 0.0 NULL
""" + LMP_TAIL

CAL_DIAMETER, CAL_SPEED = 0.00602, 0.5


def hertz_history_restitution(kn, gamma_n, m_star, r_star, speed):
    """Normal restitution of a head-on impact under gran/hertz/history's law (limit_damping)."""
    def rhs(_, y):
        d, v = y  # overlap and closing speed
        f = max(0.0, math.sqrt(r_star * max(d, 0.0)) * (kn * d - m_star * gamma_n * (-v)))
        return [v, -f / m_star]

    def parted(_, y):
        return y[0]
    parted.terminal, parted.direction = True, -1
    t_c = mat.hertz_contact_time(m_star, r_star, 0.75 * kn, speed)
    sol = solve_ivp(rhs, (0.0, 20 * t_c), [0.0, speed], events=parted, rtol=1e-10, atol=1e-16,
                    max_step=t_c / 200, first_step=t_c / 1e4)
    if not sol.t_events[0].size:
        return 0.0  # still in contact after 20 contact times: fully damped
    return -sol.y_events[0][0][1] / speed


def gamma_for_restitution(kn, m_star, r_star, speed, target):
    lo, hi = 0.0, 1.0
    while hertz_history_restitution(kn, hi, m_star, r_star, speed) > target:
        hi *= 2.0
    return brentq(lambda g: hertz_history_restitution(kn, g, m_star, r_star, speed) - target, lo, hi,
                  rtol=1e-8)


def hertz_history_params(contact):
    """gran/hertz/history coefficients equivalent to our elastic ``contact`` (see the mapping above)."""
    ratio = mat.mindlin_stiffness_ratio(contact.poisson)
    r = CAL_DIAMETER / 2
    m, _ = particle_mass_inertia(r, contact.density)
    m = float(m)
    kn, kn_w = 4.0 / 3.0 * contact.e_star_pp, 4.0 / 3.0 * contact.e_star_pw
    e_pp = collide(contact, CAL_DIAMETER, speed=CAL_SPEED, steps_per_contact=400).restitution
    e_pw = collide(contact, CAL_DIAMETER, speed=CAL_SPEED, wall=True, steps_per_contact=400).restitution
    return {"kn": kn, "kt": 2.0 * ratio * contact.e_star_pp, "mu": contact.friction,
            "gn": gamma_for_restitution(kn, m / 2, r / 2, CAL_SPEED, e_pp),
            "kn_w": kn_w, "kt_w": 2.0 * ratio * contact.e_star_pw, "mu_w": contact.wall_friction,
            "gn_w": gamma_for_restitution(kn_w, m, r, CAL_SPEED, e_pw),
            "restitution_pp": float(e_pp), "restitution_pw": float(e_pw)}


def write_data(path, eng, top):
    a = eng.alive
    rho = np.full(a.size, eng.contact.density)  # masses are set exactly in masses.in
    lines = ["hopper_sim bed", "", f"{a.size} atoms", "1 atom types", "",
             f"0.0 {eng.walls.segments[0, 2]:.9g} xlo xhi", f"-0.01 {top:.9g} ylo yhi", "-0.005 0.005 zlo zhi", "",
             "Atoms # sphere", ""]
    for k, i in enumerate(a, 1):
        lines.append(f"{k} 1 {2 * eng.radius[i]:.9g} {rho[k - 1]:.9g} {eng.pos[i, 0]:.9g} {eng.pos[i, 1]:.9g} 0.0")
    Path(path).write_text("\n".join(lines) + "\n")
    # How LAMMPS turns a 2d density into a mass has changed between versions: set it per atom.
    Path(path).with_name("masses.in").write_text(
        "".join(f"set atom {k} mass {eng.mass[i]:.9g}\n" for k, i in enumerate(a, 1)))


def start_lammps(lmp, eng, top, text, tmp):
    """Start one LAMMPS input on the bed in folder ``tmp``, its screen output to a file there
    (a pipe would fill with the per-atom 'set' lines and stall it); returns the process."""
    write_data(Path(tmp) / "bed.data", eng, top)
    (Path(tmp) / "in.bed").write_text(text)
    with open(Path(tmp) / "screen.txt", "w") as screen:
        return subprocess.Popen([lmp, "-in", "in.bed", "-log", "none"], cwd=tmp, stdout=screen,
                                stderr=subprocess.STDOUT, env=LMP_ENV)


def lammps_result(proc, tmp):
    """(wall s, steps, atoms) of a finished LAMMPS run's last 'Loop time'."""
    proc.wait()
    stdout = (Path(tmp) / "screen.txt").read_text()
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms", stdout)
    if not loops:
        raise SystemExit(f"LAMMPS failed (rc {proc.returncode}):\n{stdout[-3000:]}")
    return float(loops[-1][0]), int(loops[-1][1]), int(loops[-1][2])


def run_lammps(lmp, eng, top, text):
    """Run one LAMMPS input on the bed; returns (wall s, steps, atoms) of the last 'Loop time'."""
    with tempfile.TemporaryDirectory() as tmp:
        return lammps_result(start_lammps(lmp, eng, top, text, tmp), tmp)


def ours_beside(proc, eng, chunk):
    """Time our engine in calls of ``chunk`` steps for as long as ``proc`` (LAMMPS, on the other
    core) runs: only calls that ended before it did count, so both codes ran at once throughout.
    Returns (wall s, steps) summed over those calls."""
    wall = steps = 0
    while proc.poll() is None:
        t0 = time.perf_counter()
        eng.run(chunk)
        dt = time.perf_counter() - t0
        if proc.poll() is None:
            wall, steps = wall + dt, steps + chunk
    return wall, steps


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--particles", type=int, default=8750)
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--dt", type=float, default=2e-5)
    p.add_argument("--lmp", default="lmp")
    p.add_argument("--lammps-pair", nargs="+", choices=("granular", "hertz/history"), default=["granular"],
                   help="LAMMPS pair style(s) to time, one run each (default: granular)")
    p.add_argument("--repeat", type=int, default=1,
                   help="time every code this many times, alternating (a busy machine then hits all "
                        "alike); the ratios are of the medians")
    p.add_argument("--concurrent", action="store_true",
                   help="run each LAMMPS run and one of ours at once, one per core, ours in calls "
                        "of 2000 steps for as long as LAMMPS runs (a 2-core machine's swings then "
                        "hit both codes alike); every LAMMPS run is paired with each of our models "
                        "in turn")
    p.add_argument("--smoke", action="store_true", help=SMOKE_HELP + " (200 particles, 40 steps, once)")
    args = p.parse_args()
    if args.smoke:
        args.particles, args.steps, args.repeat = 200, 40, 1
    eng = bed(args.particles, "elastic", 0.5, args.dt, threads=1)
    top = float(eng.pos[:, 1].max()) + 0.1
    W = eng.walls.segments[0, 2]
    inputs = []
    if shutil.which(args.lmp):
        for pair in args.lammps_pair:
            if pair == "granular":
                text = LMP_INPUT.format(E=eng.contact.youngs, e=0.7, nu=eng.contact.poisson, mu=0.5, W=W,
                                        dt=args.dt, steps=args.steps)
                inputs.append(("LAMMPS granular (hertz/material, tsuji, mindlin)", text, {}))
            else:
                prm = hertz_history_params(eng.contact)
                text = HERTZ_HISTORY_INPUT.format(W=W, dt=args.dt, steps=args.steps,
                                                  **{k: f"{v:.9g}" for k, v in prm.items()})
                inputs.append(("LAMMPS gran/hertz/history", text, {"lammps_params": prm}))
    else:
        print(json.dumps({"code": "LAMMPS", "note": f"{args.lmp} not found"}))
    # Ours: the elastic bed is LAMMPS' own (a fresh one, same seed: LAMMPS' data are written from
    # the untouched settled state), the plastic one settled with its law.
    ours = {model: bed(args.particles, model, 0.5, args.dt, threads=1) for model in ("elastic", "plastic")}
    for o in ours.values():
        o.run(200)
    runs = {}
    paired = {}  # with --concurrent: "ours / LAMMPS" -> the ratio of each pair that ran at once

    def record(code, atoms, steps, wall, rep, extra=None):
        runs.setdefault(code, []).append({"code": code, "particles": atoms, "steps": steps,
                                          "wall_time_s": wall, "particle_steps_per_s": atoms * steps / wall,
                                          **(extra if extra and rep == 0 else {})})
        print(json.dumps({**runs[code][-1], "repeat": rep}), flush=True)

    for rep in range(args.repeat):
        if args.concurrent:
            for code, text, extra in inputs:
                for model, o in ours.items():
                    with tempfile.TemporaryDirectory() as tmp:
                        proc = start_lammps(args.lmp, eng, top, text, tmp)
                        wall_o, steps_o = ours_beside(proc, o, 2000)
                        wall, steps, atoms = lammps_result(proc, tmp)
                    lmp_code, our_code = f"{code} [beside {model}]", f"hopper_sim ({model}, mu = 0.5) [beside {code}]"
                    record(lmp_code, atoms, steps, wall, rep, extra)
                    record(our_code, int(o.alive.size), steps_o, wall_o, rep)
                    paired.setdefault(f"{our_code} / {lmp_code}", []).append(
                        runs[our_code][-1]["particle_steps_per_s"] / runs[lmp_code][-1]["particle_steps_per_s"])
            continue
        for code, text, extra in inputs:
            wall, steps, atoms = run_lammps(args.lmp, eng, top, text)
            record(code, atoms, steps, wall, rep, extra)
        for model, o in ours.items():
            t0 = time.perf_counter()
            o.run(args.steps)
            record(f"hopper_sim ({model}, mu = 0.5)", int(o.alive.size), args.steps,
                   time.perf_counter() - t0, rep)
    med = {code: float(np.median([r["particle_steps_per_s"] for r in rs])) for code, rs in runs.items()}
    lmp_codes = [c for c in med if c.startswith("LAMMPS")]
    our_codes = [c for c in med if c.startswith("hopper_sim")]
    if args.concurrent:  # the median over the pairs that ran at once
        ratios = {k: float(np.median(v)) for k, v in paired.items()}
    else:
        ratios = {f"{o} / {r}": med[o] / med[r] for r in lmp_codes for o in our_codes}
    if lmp_codes:
        print(json.dumps({"repeats": args.repeat, "concurrent": args.concurrent,
                          **({"median_particle_steps_per_s": med} if args.repeat > 1 else {}),
                          "ratios_ours_over_lammps": ratios,
                          **({"paired_ratios": paired} if args.concurrent else {})}))


if __name__ == "__main__":
    main()
