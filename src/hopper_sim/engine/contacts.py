"""Contact forces of the current state, for force-chain pictures (read-only on history)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..contact.dispatch import normal_force, tangential_stiffness
from . import kernel
from .neighbors import segment_contact


@njit(cache=True)
def _pair_forces(pos, vel, radius, mass, alive, nb_start, nb_j, nb_xi, nb_pl, nb_geo, walls, corners,
                 wn_idx, wn_xi, wn_pl, prm, iprm):
    """The kernel's forces (``contact.dispatch``), on a copy of each contact's history."""
    law, shape, tmodel = iprm[kernel.NORMAL_MODEL], iprm[kernel.SHAPE], iprm[kernel.TANGENTIAL_MODEL]
    beta, gamma, f_yield, thick = prm[kernel.BETA], prm[kernel.GAMMA], prm[kernel.FYIELD], prm[kernel.THICKNESS]
    hist = np.zeros((1, nb_pl.shape[1]))
    n_max = nb_j.size + wn_idx.size
    out_i = np.empty(n_max, np.int64)
    out_j = np.empty(n_max, np.int64)
    out = np.empty((n_max, 4))  # fn, ft, contact x, contact y
    m = 0
    for k in range(alive.size):
        i = alive[k]
        for e in range(nb_start[i], nb_start[i + 1]):
            j = nb_j[e]
            dx, dy = pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1]
            d = math.sqrt(dx * dx + dy * dy)
            rsum = radius[i] + radius[j]
            if d >= rsum:
                continue
            alpha = rsum - d
            nx, ny = dx / d, dy / d
            share_i = nb_geo[e, 0]  # the pair's geometry as the kernel reads it
            r_star = radius[j] * share_i
            kn = 4.0 / 3.0 * prm[kernel.ESTAR_PP] * nb_geo[e, 1]
            hist[0, :] = nb_pl[e, :]
            adot = (vel[i, 0] - vel[j, 0]) * nx + (vel[i, 1] - vel[j, 1]) * ny
            fn, k_el = normal_force(law, shape, alpha, adot, kn, prm[kernel.ESTAR_PP], thick, rsum,
                                    mass[i], mass[j], beta, gamma, f_yield, hist, 0)
            kt = tangential_stiffness(tmodel, shape, prm[kernel.KT_RATIO], kn,
                                      prm[kernel.KT_REF] * r_star, prm[kernel.ESTAR_PP], thick, rsum,
                                      k_el)
            li = d * share_i
            out_i[m], out_j[m] = i, j
            out[m, 0], out[m, 1] = fn, -kt * nb_xi[e]
            out[m, 2], out[m, 3] = pos[i, 0] + li * nx, pos[i, 1] + li * ny
            m += 1
        for s in range(wn_idx.shape[1]):
            w = wn_idx[i, s]
            if w < 0:
                break
            d, qx, qy = segment_contact(pos[i, 0], pos[i, 1], walls[w, 0], walls[w, 1], walls[w, 2],
                                        walls[w, 3], corners[w, 0], corners[w, 1])
            if d >= radius[i] or d <= 0.0:
                continue
            alpha = radius[i] - d
            kn = 4.0 / 3.0 * prm[kernel.ESTAR_PW] * math.sqrt(radius[i])
            hist[0, :] = wn_pl[i, s, :]
            adot = (vel[i, 0] * (qx - pos[i, 0]) + vel[i, 1] * (qy - pos[i, 1])) / d
            fn, k_el = normal_force(law, shape, alpha, adot, kn, prm[kernel.ESTAR_PW], thick, radius[i],
                                    mass[i], 0.0, beta, gamma, f_yield, hist, 0)
            kt = tangential_stiffness(tmodel, shape, prm[kernel.KT_RATIO], kn,
                                      prm[kernel.KT_REF] * radius[i], prm[kernel.ESTAR_PW], thick, radius[i],
                                      k_el)
            out_i[m], out_j[m] = i, -1 - w
            out[m, 0], out[m, 1] = fn, -kt * wn_xi[i, s]
            out[m, 2], out[m, 3] = qx, qy
            m += 1
    return out_i[:m], out_j[:m], out[:m]


def contact_forces(engine):
    """Every contact of the current state: i, j (particles by their own index, ``Engine.ids``,
    whatever slots they sit in; j = -1 - wall index for a wall), F_n, F_t, point."""
    i, j, f = _pair_forces(engine.pos, engine.vel, engine.radius, engine.mass, engine.alive, *engine.nb,
                           engine.walls.segments, engine.walls.corners, *engine.wn, engine.prm,
                           engine.iprm)
    i = engine.ids[i]
    j = np.where(j >= 0, engine.ids[np.maximum(j, 0)], j)
    return {"i": i, "j": j, "fn": f[:, 0], "ft": f[:, 1], "x": f[:, 2], "y": f[:, 3]}
