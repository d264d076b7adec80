"""One contact's forces, for the step and for every picture of it (``kernel._chunk_forces``,
``contacts``): the same compiled arithmetic, so a force-chain picture is the step's to the bit.

A scene's laws arrive as the kernel's optional sub-model arguments (``Engine.units``: None where
the scene does not use one), turned into a tuple of codes and parameters by ``scene_laws``; numba
compiles a version per combination with the unused branches pruned.
"""

from __future__ import annotations

import math

from numba import njit

from ..contact.dispatch import normal_force, rolling_stiffness, tangential_stiffness
from ..contact.laws import (
    DISK, ELASTIC, PLASTIC, RESTITUTION, SPHERE, TANGENTIAL_CONSTANT, TANGENTIAL_MINDLIN,
    cundall_strack_force, rolling_torque)


@njit(cache=True, inline="always")
def scene_laws(beta, kt_ratio, roll_column, disks, rolling, plastic, restitution, constant_kt):
    """(normal law, shape, tangential rule, beta, gamma, F_yield, thickness, k_t ratio,
    k_t's reference overlap per unit of R*, the rolling torque's history column) of a scene
    from its sub-model arguments; ``beta``, ``kt_ratio``, ``roll_column``: the elastic law's
    damping, Mindlin's ratio and the column, as ``Engine`` sets them."""
    gamma, f_yield = 0.0, math.inf
    if plastic is not None:
        law, f_yield = PLASTIC, plastic[0]
    elif restitution is not None:
        law, gamma = RESTITUTION, restitution[0]
    else:
        law = ELASTIC
    if constant_kt is not None:
        tmodel, kt_ref = TANGENTIAL_CONSTANT, constant_kt[0]
    else:
        tmodel, kt_ref = TANGENTIAL_MINDLIN, 0.0
    if disks is not None:
        shape, thick = DISK, disks[0]
    else:
        shape, thick = SPHERE, 0.0
    return law, shape, tmodel, beta, gamma, f_yield, thick, kt_ratio, kt_ref, roll_column


@njit(cache=True, inline="always")
def unit_normal(dx, dy, d):
    """(dx, dy) / d by one division: divisions and square roots are the slowest of a contact's
    operations and share one unit."""
    inv_d = 1.0 / d
    return dx * inv_d, dy * inv_d


@njit(cache=True, inline="always")
def pair_contact(laws, rolling, alpha, nx, ny, dvx, dvy, wi, li, wj, lj, kn, e_star, r_sum,
                 r_star, m_i, m_j, mu, dt, xi, hist, e):
    """The forces of one closed contact of overlap ``alpha`` along the unit normal (nx, ny)
    from i to j: returns (closing speed, F_n, F_t, rolling torque on i, new tangential spring).
    ``laws``: ``scene_laws``; ``rolling``: the scene's argument (None: no rolling resistance).
    (dvx, dvy) = v_i - v_j; spins wi, wj at lever arms li, lj from the centres to the contact
    point (a wall: wj = lj = 0); ``kn`` Hertz's k_n of a sphere pair; r_sum = R_i + R_j (a wall:
    R_i), r_star the reduced radius (a wall: R_i); m_j = 0: a wall. The tangential spring
    ``xi`` advances by v_t dt (dt = 0: the force of the spring as it stands) and is capped at
    mu F_n; ``hist[e]``, the contact's history row, is updated (plastic state, rolling torque)."""
    law, shape, tmodel, beta, gamma, f_yield, thick, kt_ratio, kt_ref, roll = laws
    closing = dvx * nx + dvy * ny
    fn, k_el = normal_force(law, shape, alpha, closing, kn, e_star, thick, r_sum, m_i, m_j, beta,
                            gamma, f_yield, hist, e)
    ft = 0.0
    if mu > 0.0:
        # t = z x n
        vt = -dvx * ny + dvy * nx + wi * li + wj * lj
        kt = tangential_stiffness(tmodel, shape, kt_ratio, kn, kt_ref * r_star, e_star, thick,
                                  r_sum, k_el)
        ft, xi = cundall_strack_force(xi, vt, dt, kt, mu * fn)
    m_r = 0.0
    if rolling is not None:
        mu_roll = rolling[0]
        kr = rolling_stiffness(shape, mu_roll, r_star, kn, alpha, e_star, thick, r_sum)
        m_r = rolling_torque(hist[e, roll], wi - wj, dt, kr, mu_roll * r_star * fn)
        hist[e, roll] = m_r
    return closing, fn, ft, m_r, xi
