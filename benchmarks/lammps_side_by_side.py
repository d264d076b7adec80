"""Our kernel and LAMMPS' GRANULAR package on the same settled bed, same dt, one core each.

    python benchmarks/lammps_side_by_side.py [--particles 8750] [--steps 20000] [--lmp lmp]

Needs LAMMPS on the PATH (Debian: apt-get install lammps). The bed is settled by hopper_sim,
written as a LAMMPS data file, and
run by both codes from the same positions (each atom's mass set explicitly to its sphere's): LAMMPS with pair_style granular hertz/material +
tsuji damping + mindlin tangential history, 2D (fix enforce2d), skin 1 mm, as in the issue's
reference figure. Prints one JSON line per code.
"""

import argparse
import json
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from hopper_sim.bench import bed

LMP_INPUT = """units si
dimension 2
atom_style sphere
boundary f f p
comm_modify vel yes
read_data bed.data
include masses.in
pair_style granular
pair_coeff * * hertz/material {E} {e} {nu} tangential mindlin NULL 1.0 {mu} damping tsuji
neighbor 0.001 bin
neigh_modify delay 0 every 1 check yes
fix walls all wall/gran granular hertz/material {E} {e} {nu} tangential mindlin NULL 1.0 {mu} damping tsuji xplane 0.0 {W}
fix floor all wall/gran granular hertz/material {E} {e} {nu} tangential mindlin NULL 1.0 {mu} damping tsuji yplane 0.0 NULL
fix 1 all nve/sphere
fix 2 all gravity 9.81 vector 0 -1 0
fix 3 all enforce2d
timestep {dt}
thermo 1000
run 200
run {steps}
"""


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


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--particles", type=int, default=8750)
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--dt", type=float, default=2e-5)
    p.add_argument("--lmp", default="lmp")
    args = p.parse_args()
    eng = bed(args.particles, "elastic", 0.5, args.dt, threads=1)
    top = float(eng.pos[:, 1].max()) + 0.1
    if shutil.which(args.lmp):
        with tempfile.TemporaryDirectory() as tmp:
            write_data(Path(tmp) / "bed.data", eng, top)
            (Path(tmp) / "in.bed").write_text(LMP_INPUT.format(E=eng.contact.youngs, e=0.7, nu=eng.contact.poisson,
                                                               mu=0.5, W=eng.walls.segments[0, 2], dt=args.dt,
                                                               steps=args.steps))
            out = subprocess.run([args.lmp, "-in", "in.bed", "-log", "none"], cwd=tmp, capture_output=True,
                                 text=True, env={"OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"})
            loops = re.findall(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms", out.stdout)
            if not loops:
                raise SystemExit(f"LAMMPS failed:\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}")
            wall, steps, atoms = float(loops[-1][0]), int(loops[-1][1]), int(loops[-1][2])
            print(json.dumps({"code": "LAMMPS granular (hertz/material, tsuji, mindlin)", "particles": atoms,
                              "steps": steps, "wall_time_s": wall, "particle_steps_per_s": atoms * steps / wall}))
    else:
        print(json.dumps({"code": "LAMMPS", "note": f"{args.lmp} not found"}))
    for model in ("elastic", "plastic"):
        ours = bed(args.particles, model, 0.5, args.dt, threads=1)
        ours.run(200)
        t0 = time.perf_counter()
        ours.run(args.steps)
        wall = time.perf_counter() - t0
        print(json.dumps({"code": f"hopper_sim ({model}, mu = 0.5)", "particles": int(ours.alive.size),
                          "steps": args.steps, "wall_time_s": wall,
                          "particle_steps_per_s": ours.alive.size * args.steps / wall}))


if __name__ == "__main__":
    main()
