"""Contact laws as small numba functions, one job each (SPEC 2).

Sign conventions: ``alpha`` > 0 is the overlap, ``alpha_dot`` > 0 a closing normal velocity,
the returned normal force is repulsive and never negative.
"""

from __future__ import annotations

import math

from numba import njit

ELASTIC = 0
PLASTIC = 1

TANGENTIAL_MINDLIN = 0
TANGENTIAL_CONSTANT = 1

# Per-contact plastic history: largest overlap reached, plastic overlap, unloading stiffness
# k_n sqrt(R_bar) (0 while the contact never yielded).
PL_ALPHA_MAX = 0
PL_ALPHA_P = 1
PL_K_UNLOAD = 2
PLASTIC_HISTORY = 3


@njit(cache=True, inline="always")
def hertz_dashpot_force(alpha, alpha_dot, kn, beta):
    """Elastic Hertz + beta alpha alpha_dot (eq. 2.5), clamped at zero (no attraction)."""
    f = kn * alpha * math.sqrt(alpha) + beta * alpha * alpha_dot
    return f if f > 0.0 else 0.0


@njit(cache=True, inline="always")
def thornton_ning_force(alpha, kn, f_yield, hist, e):
    """Thornton & Ning elasto-plastic normal force; updates the contact's history row ``hist[e]``.

    Loading past the largest overlap: Hertz until F_y, then F_y + k_y (alpha - alpha_y) with
    k_y = 3/2 F_y / alpha_y (eq. 2.6). Below it: the Hertz curve of radius ratio
    R_bar = (F_y/F_max) ((2F_max + F_y)/(3F_y))^(3/2) through (alpha_max, F_max) (eq. 2.8).
    """
    if alpha >= hist[e, PL_ALPHA_MAX]:
        hist[e, PL_ALPHA_MAX] = alpha
        f_el = kn * alpha * math.sqrt(alpha)
        if f_el <= f_yield:
            return f_el
        alpha_y = (f_yield / kn) ** (2.0 / 3.0)
        f_max = f_yield + 1.5 * f_yield / alpha_y * (alpha - alpha_y)
        r_bar = f_yield / f_max * ((2.0 * f_max + f_yield) / (3.0 * f_yield)) ** 1.5
        k_unload = kn * math.sqrt(r_bar)
        hist[e, PL_K_UNLOAD] = k_unload
        hist[e, PL_ALPHA_P] = alpha - (f_max / k_unload) ** (2.0 / 3.0)
        return f_max
    k_unload = hist[e, PL_K_UNLOAD]
    if k_unload == 0.0:
        return kn * alpha * math.sqrt(alpha)
    d = alpha - hist[e, PL_ALPHA_P]
    return k_unload * d * math.sqrt(d) if d > 0.0 else 0.0


@njit(cache=True, inline="always")
def tangential_stiffness(model, kn, alpha, ratio, alpha_ref):
    """Mindlin k_t = ratio * dF/dalpha of Hertz at the current overlap, or the same at alpha_ref."""
    a = alpha if model == TANGENTIAL_MINDLIN else alpha_ref
    return ratio * 1.5 * kn * math.sqrt(a)


@njit(cache=True, inline="always")
def cundall_strack_force(xi, v_t, dt, kt, cap):
    """Advance the tangential spring by v_t dt and cap it at Coulomb; returns (F_t, new xi).

    In 2D the tangent is perpendicular to the normal in the plane, so a scalar spring along it
    is automatically kept in the current tangent direction.
    """
    xi = xi + v_t * dt
    ft = -kt * xi
    if abs(ft) > cap:
        ft = -cap if xi > 0.0 else cap
        xi = -ft / kt if kt > 0.0 else 0.0
    return ft, xi
