"""The constant-restitution law side by side with LAMMPS, on the head-on collision of two equal
thesis beads (0.602 cm, 1035 kg/m^3, E = 4.8 MPa, nu = 0.5).

    python benchmarks/lammps_restitution.py [--lmp lmp] [--target 0.7] [--speeds ...] [--smoke]

LAMMPS 2021 (`apt-get install lammps`) has `pair granular hertz/material ... damping tsuji`:
F_d = alpha sqrt(m* k_s) v with k_s = F_el / delta the secant stiffness and alpha Tsuji's
polynomial in the target e. That is our `restitution` law with gamma = alpha / sqrt(3/2)
(ours multiplies sqrt(m* dF/d delta), and dF/d delta = 3/2 k_s for Hertz). `limit_damping` is
our clamp of the total normal force at zero. The script prints both codes' restitution at
0.05-2 m/s for Tsuji's alpha, and ours with its own fitted gamma, which meets the target (one
JSON line per speed, then a table; without LAMMPS, ours only).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from common import SMOKE_HELP

from hopper_sim.collide import calibrated, collide
from hopper_sim.contact.units import ContactModel

LAMMPS_INPUT = """units si
atom_style sphere
atom_modify map array
boundary f f f
region box block -0.05 0.05 -0.05 0.05 -0.05 0.05
create_box 1 box
create_atoms 1 single -0.00302 0 0
create_atoms 1 single 0.00302 0 0
set atom * diameter 0.00602 density 1035
group a id 1
group b id 2
velocity a set {half} 0 0
velocity b set -{half} 0 0
pair_style granular
pair_coeff * * hertz/material 4.8e6 {target} 0.5 damping tsuji tangential linear_nohistory 0.0 0.0 limit_damping
comm_modify vel yes
neighbor 0.001 bin
fix 1 all nve/sphere
timestep 1e-7
variable vrel equal vx[1]-vx[2]
run {steps}
print "RESULT $(-v_vrel/{speed})"
"""


def tsuji_alpha(e):
    return (1.2728 - 4.2783 * e + 11.087 * e**2 - 22.348 * e**3 + 27.467 * e**4 - 18.022 * e**5
            + 4.8218 * e**6)


def lammps_restitution(lmp, speed, target):
    steps = int(4e-3 / 1e-7 / max(speed, 0.05) ** 0.2)  # well past the ~0.5 ms contact
    with tempfile.TemporaryDirectory() as tmp:
        inp = Path(tmp) / "in.collide"
        inp.write_text(LAMMPS_INPUT.format(half=speed / 2, speed=speed, target=target, steps=steps))
        out = subprocess.run([lmp, "-in", str(inp), "-log", "none"], capture_output=True, text=True,
                             cwd=tmp, check=True).stdout
    return float(re.search(r"RESULT (\S+)", out).group(1))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--lmp", default="lmp")
    p.add_argument("--target", type=float, default=0.7)
    p.add_argument("--speeds", type=float, nargs="+", default=[0.05, 0.2, 0.5, 1.0, 2.0], help="m/s")
    p.add_argument("--smoke", action="store_true", help=SMOKE_HELP + " (0.5 m/s only)")
    args = p.parse_args()
    if args.smoke:
        args.speeds = [0.5]
    have_lmp = shutil.which(args.lmp) is not None
    if not have_lmp:
        print(json.dumps({"code": "LAMMPS", "note": f"{args.lmp} not found: ours only"}), flush=True)
    base = ContactModel(model="restitution", friction=0.0, wall_friction=0.0)
    tsuji = ContactModel(model="restitution", damping_ratio=tsuji_alpha(args.target) / math.sqrt(1.5),
                         friction=0.0, wall_friction=0.0)
    fitted = calibrated(base, args.target, 0.5)
    print(f"target e = {args.target}; Tsuji's alpha = {tsuji_alpha(args.target):.5f} "
          f"(gamma = {tsuji.damping_ratio:.5f}); ours fitted gamma = {fitted.damping_ratio:.5f}")
    rows = []
    for v in args.speeds:
        e_lmp = lammps_restitution(args.lmp, v, args.target) if have_lmp else None
        e_same = collide(tsuji, speed=v, steps_per_contact=2000).restitution
        e_fit = collide(fitted, speed=v, steps_per_contact=2000).restitution
        rows.append({"speed_m_s": v, "target": args.target, "lammps_tsuji": e_lmp,
                     "ours_same_law": e_same, "ours_fitted": e_fit})
        print(json.dumps(rows[-1]), flush=True)
    print(f"{'speed m/s':>10} {'LAMMPS tsuji':>13} {'ours, same law':>15} {'ours, fitted':>13}")
    for r in rows:
        e_lmp = "" if r["lammps_tsuji"] is None else f"{r['lammps_tsuji']:.6f}"
        print(f"{r['speed_m_s']:10.2f} {e_lmp:>13} {r['ours_same_law']:15.6f} {r['ours_fitted']:13.6f}")


if __name__ == "__main__":
    main()
