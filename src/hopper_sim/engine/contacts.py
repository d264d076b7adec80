"""Contact forces of the current state, for force-chain pictures (read-only on history)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import kernel
from .neighbors import segment_contact
from .pair import pair_contact, scene_laws, unit_normal

# Columns of ``_pair_forces``' rows
FN, FT, X, Y, NX, NY, ARM_I, ARM_J, ROLL = range(9)


@njit(cache=True)
def _pair_forces(pos, vel, omega, radius, mass, alive, nb_start, nb_j, nb_xi, nb_pl, nb_geo, walls,
                 corners, wn_idx, wn_xi, wn_pl, prm, iprm, disks, rolling, plastic, restitution,
                 constant_kt):
    """Every closed contact's forces by the step's own ``pair.pair_contact``, in the step's
    order, with the tangential springs as they stand (dt = 0, as ``Engine.compute_forces``),
    on a copy of each contact's history. Rows: F_n, F_t, the contact point, the unit normal
    from i, the lever arms of i and j, the rolling torque on i (``FN`` ... ``ROLL``)."""
    laws = scene_laws(prm[kernel.BETA], prm[kernel.KT_RATIO], iprm[kernel.ROLL_COLUMN], disks,
                      rolling, plastic, restitution, constant_kt)
    uses_mass = restitution is not None
    e_pp, e_pw = prm[kernel.ESTAR_PP], prm[kernel.ESTAR_PW]
    mu_pp, mu_pw = prm[kernel.MU_PP], prm[kernel.MU_PW]
    hist = np.zeros((1, nb_pl.shape[1]))
    n_max = nb_j.size + wn_idx.size
    out_i = np.empty(n_max, np.int64)
    out_j = np.empty(n_max, np.int64)
    out = np.zeros((n_max, 9))
    m = 0
    for k in range(alive.size):
        i = alive[k]
        for e in range(nb_start[i], nb_start[i + 1]):
            j = nb_j[e]
            dx, dy = pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1]
            rsum = radius[i] + radius[j]
            d2 = dx * dx + dy * dy
            if d2 >= rsum * rsum:
                continue
            d = math.sqrt(d2)
            alpha = rsum - d
            nx, ny = unit_normal(dx, dy, d)
            share_i = nb_geo[e, 0]  # the pair's geometry as the step reads it
            r_star = radius[j] * share_i
            kn = 4.0 / 3.0 * e_pp * nb_geo[e, 1]
            li = d * share_i
            lj = d - li
            hist[0, :] = nb_pl[e, :]
            _, fn, ft, m_r, _ = pair_contact(
                laws, rolling, alpha, nx, ny, vel[i, 0] - vel[j, 0], vel[i, 1] - vel[j, 1],
                omega[i], li, omega[j], lj, kn, e_pp, rsum, r_star, mass[i],
                mass[j] if uses_mass else 1.0, mu_pp, 0.0, nb_xi[e], hist, 0)
            out_i[m], out_j[m] = i, j
            out[m, FN], out[m, FT], out[m, ROLL] = fn, ft, m_r
            out[m, X], out[m, Y] = pos[i, 0] + li * nx, pos[i, 1] + li * ny
            out[m, NX], out[m, NY], out[m, ARM_I], out[m, ARM_J] = nx, ny, li, lj
            m += 1
        for s in range(wn_idx.shape[1]):
            w = wn_idx[i, s]
            if w < 0:
                break
            d, qx, qy = segment_contact(pos[i, 0], pos[i, 1], walls[w, 0], walls[w, 1], walls[w, 2],
                                        walls[w, 3], corners[w, 0], corners[w, 1])
            ri = radius[i]
            if d >= ri or d <= 0.0:
                continue
            alpha = ri - d
            nx, ny = unit_normal(qx - pos[i, 0], qy - pos[i, 1], d)
            kn = 4.0 / 3.0 * e_pw * math.sqrt(ri)
            hist[0, :] = wn_pl[i, s, :]
            _, fn, ft, m_r, _ = pair_contact(
                laws, rolling, alpha, nx, ny, vel[i, 0], vel[i, 1], omega[i], d, 0.0, 0.0, kn,
                e_pw, ri, ri, mass[i], 0.0, mu_pw, 0.0, wn_xi[i, s], hist, 0)
            out_i[m], out_j[m] = i, -1 - w
            out[m, FN], out[m, FT], out[m, ROLL] = fn, ft, m_r
            out[m, X], out[m, Y] = qx, qy
            out[m, NX], out[m, NY], out[m, ARM_I] = nx, ny, d
            m += 1
    return out_i[:m], out_j[:m], out[:m]


def contact_rows(engine):
    """(i, j, rows) of every contact of the current state by slot (``_pair_forces``; a wall:
    j = -1 - wall index)."""
    units = engine.units
    return _pair_forces(engine.pos, engine.vel, engine.omega, engine.radius, engine.mass,
                        engine.alive, *engine.nb, engine.walls.segments, engine.walls.corners,
                        *engine.wn, engine.prm, engine.iprm, units[0], units[1], *units[3:])


def contact_forces(engine):
    """Every contact of the current state: i, j (particles by their own index, ``Engine.ids``,
    whatever slots they sit in; j = -1 - wall index for a wall), F_n, F_t, point."""
    i, j, f = contact_rows(engine)
    i = engine.ids[i]
    j = np.where(j >= 0, engine.ids[np.maximum(j, 0)], j)
    return {"i": i, "j": j, "fn": f[:, FN], "ft": f[:, FT], "x": f[:, X], "y": f[:, Y]}
