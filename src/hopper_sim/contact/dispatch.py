"""The one place where a scene's choice of sub-models becomes forces: used by the kernel's step
and by the force-chain output alike, so that the two cannot disagree.

Each function is inlined into its caller; a scene's law is a predictable branch.
"""

from __future__ import annotations

import math

from numba import njit

from .laws import (
    DISK,
    PLASTIC,
    RESTITUTION,
    TANGENTIAL_MINDLIN,
    hertz_dashpot_force,
    line_contact_force,
    thornton_ning_force,
    viscous_restitution_force,
)


@njit(cache=True)
def reduced_mass(m_i, m_j):
    return m_i if m_j == 0.0 else m_i * m_j / (m_i + m_j)


@njit(cache=True, inline="always")
def normal_force(law, shape, alpha, alpha_dot, kn, e_star, thickness, r_sum, m_i, m_j, beta, gamma,
                 f_yield, hist, e):
    """(repulsive normal force, k_el) of one contact; ``hist[e]`` is its history row (plastic
    law).

    ``kn`` is Hertz's k_n = 4/3 E* sqrt(R*) of a sphere contact; a disk contact uses E*, its
    thickness and ``r_sum`` (R1 + R2, or R against a wall) instead. ``m_j`` = 0: a wall. k_el is
    the elastic stiffness dF_el/dalpha at alpha (a sphere's 3/2 k_n sqrt(alpha), a disk's from
    its line-contact solve), found with the force: ``tangential_stiffness`` takes it instead of
    working it out again.
    """
    if shape == DISK:
        f_el, k_el = line_contact_force(alpha, e_star, thickness, r_sum)
        if law == RESTITUTION:
            return viscous_restitution_force(f_el, k_el, alpha_dot, gamma, reduced_mass(m_i, m_j)), k_el
        f = f_el + beta * alpha * alpha_dot
        return (f if f > 0.0 else 0.0), k_el
    # one square root of alpha for the force and the stiffness
    sq = math.sqrt(alpha)
    f_hertz = kn * alpha * sq
    k_el = 1.5 * kn * sq
    if law == PLASTIC:
        return thornton_ning_force(alpha, f_hertz, kn, f_yield, hist, e), k_el
    if law == RESTITUTION:
        return viscous_restitution_force(f_hertz, k_el, alpha_dot, gamma,
                                         reduced_mass(m_i, m_j)), k_el
    return hertz_dashpot_force(f_hertz, alpha, alpha_dot, beta), k_el


@njit(cache=True, inline="always")
def tangential_stiffness(model, shape, ratio, kn, alpha_ref, e_star, thickness, r_sum, k_el):
    """Mindlin k_t = ratio * dF_el/dalpha at the current overlap (``k_el``, from
    ``normal_force``), or the same at alpha_ref."""
    if model == TANGENTIAL_MINDLIN:
        return ratio * k_el
    if shape == DISK:
        return ratio * line_contact_force(alpha_ref, e_star, thickness, r_sum)[1]
    return ratio * 1.5 * kn * math.sqrt(alpha_ref)


@njit(cache=True)
def rolling_stiffness(shape, mu_roll, r_star, kn, alpha, e_star, thickness, r_sum):
    """k_r = 2.25 mu_r^2 R*^2 k_s, k_s = F_el / alpha the secant normal stiffness (LIGGGHTS
    ``epsd2``: 2.25 kn rmu^2 reff^2 with its Hertz kn = 4/3 Y* sqrt(R* delta))."""
    if shape == DISK:
        k_s = line_contact_force(alpha, e_star, thickness, r_sum)[0] / alpha
    else:
        k_s = kn * math.sqrt(alpha)
    return 2.25 * mu_roll * mu_roll * r_star * r_star * k_s
