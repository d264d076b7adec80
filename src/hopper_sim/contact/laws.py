"""Contact laws as small numba functions, one job each (docs/model.md#contact-laws).

Sign conventions: ``alpha`` > 0 is the overlap, ``alpha_dot`` > 0 a closing normal velocity,
the returned normal force is repulsive and never negative.
"""

from __future__ import annotations

import math

import numpy as np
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
def hertz_dashpot_force(f_hertz, alpha, alpha_dot, beta):
    """Elastic Hertz ``f_hertz`` = k_n alpha^(3/2) + beta alpha alpha_dot (eq. 2.5), clamped at
    zero (no attraction)."""
    f = f_hertz + beta * alpha * alpha_dot
    return f if f > 0.0 else 0.0


@njit(cache=True, inline="always")
def thornton_ning_force(alpha, f_hertz, kn, f_yield, hist, e):
    """Thornton & Ning elasto-plastic normal force; updates the contact's history row ``hist[e]``.
    ``f_hertz`` = k_n alpha^(3/2), the elastic force at this overlap (the caller's square root
    of alpha serves the tangential stiffness too).

    Loading past the largest overlap: Hertz until F_y, then F_y + k_y (alpha - alpha_y) with
    k_y = 3/2 F_y / alpha_y (eq. 2.6). Below it: the Hertz curve of radius ratio
    R_bar = (F_y/F_max) ((2F_max + F_y)/(3F_y))^(3/2) through (alpha_max, F_max) (eq. 2.8).

    Past yield all of it follows from g = F_el / F_y = (alpha / alpha_y)^(3/2), so a loading
    step costs one power where the textbook form takes three: with a = alpha / alpha_y = g^(2/3),
    F_max = F_y x with x = (3a - 1) / 2, and (2 F_max + F_y) / (3 F_y) = a, so R_bar = a^(3/2) / x
    = g / x and k_unload = k_n sqrt(g / x); the unloading curve k_unload (alpha - alpha_p)^(3/2)
    meets F_max at alpha_p = alpha (1 - x / g).
    """
    if alpha >= hist[e, PL_ALPHA_MAX]:
        hist[e, PL_ALPHA_MAX] = alpha
        if f_hertz <= f_yield:
            return f_hertz
        g = f_hertz / f_yield
        x = 1.5 * g ** (2.0 / 3.0) - 0.5
        hist[e, PL_K_UNLOAD] = kn * math.sqrt(g / x)
        hist[e, PL_ALPHA_P] = alpha * (1.0 - x / g)
        return f_yield * x
    k_unload = hist[e, PL_K_UNLOAD]
    if k_unload == 0.0:
        return f_hertz
    d = alpha - hist[e, PL_ALPHA_P]
    return k_unload * d * math.sqrt(d) if d > 0.0 else 0.0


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


# Normal laws (codes shared by the registry in contact/units.py and the kernel's dispatcher).
RESTITUTION = 2

# Elasticity of the contact geometry.
SPHERE = 0
DISK = 1


FOLD_T = 2.0  # t = ln(4 r_sum / q) where alpha(q) folds back: alpha = 4 r_sum e^-2
FOLD_S = math.exp(-FOLD_T)  # alpha / (4 r_sum) at the fold


@njit(cache=True, inline="always")
def _halley_line_log(t, big_l):
    """The root of f(t) = t - ln(t - 1) - L (convex and increasing for t > 2) by Halley's
    method from t: each step's error is about the cube of the last step's, so it stops once
    the error left after a step, below |step|^3, is under 1e-15 t."""
    for _ in range(40):
        u = 1.0 / (t - 1.0)
        f = t - math.log(t - 1.0) - big_l
        fp = 1.0 - u
        step = 2.0 * f * fp / (2.0 * fp * fp - f * u * u)
        t -= step
        if step * step * abs(step) < 1e-15 * t:
            break
    return t


def _line_log_starts(first, per_unit, count):
    """t at L = first + k / per_unit, k < count, solved to round-off from L + ln L. Pure Python
    (math.log, the C library's, as the compiled code calls it): the same table on every
    machine, built in milliseconds at import, with nothing to compile."""
    solve = _halley_line_log.py_func
    return np.array([solve(big_l + math.log(big_l), big_l)
                     for big_l in (first + k / per_unit for k in range(count))])


# Starting points of the solve below: t(L) on L = 3 ... 36 every 1/128. Linear interpolation
# between them is within 3e-6 of the root (t'' = -(t - 1) / (t - 2)^3 is largest at L = 3), so
# one Halley step lands within round-off. L = 3 is alpha = 0.2 r_sum, deeper than a run's
# contacts reach; L = 36 an approach of 1e-15 r_sum, a contact's first touch.
LINE_L_FIRST, LINE_L_PER_UNIT = 3.0, 128.0
LINE_LOG_STARTS = _line_log_starts(LINE_L_FIRST, LINE_L_PER_UNIT, 33 * 128 + 1)


@njit(cache=True, inline="always")
def line_contact_solve(alpha, r_sum):
    """(t, q): t = ln(4 r_sum / q) and q = P / (pi E* L) of a line contact pressed by ``alpha``
    (Johnson, Contact Mechanics, eq. 5.36, two bodies of one material:
    alpha = q (ln(4 r_sum / q) - 1), r_sum = R1 + R2; a flat wall: r_sum = R of the disk, see
    docs/model.md#disks).

    The logarithm's length scale is each body's own radius: the approach is that of the
    centres. With t, alpha / (4 r_sum) = e^-t (t - 1): the root of f(t) = t - ln(t - 1) - L,
    L = ln(4 r_sum / alpha). Halley's method (``_halley_line_log``) starts from the table of
    roots interpolated at L (one step to round-off: two logarithms in all), or outside the
    table at L + ln L, the root t* = L + ln(t* - 1) to first order (within 0.15 of it up to
    alpha = 0.4 r_sum, and above 2 for every L > 2, so the step never meets f' = 0 at t = 2;
    two or three steps). Then q = 4 r_sum e^-t = alpha / (t - 1) by the relation itself, which
    saves the exponential. Past t = 2 (alpha > 0.54 r_sum, far beyond any overlap a run accepts)
    the relation folds back: t and q are held at the fold.
    """
    s = alpha / (4.0 * r_sum)
    if s >= FOLD_S:
        return FOLD_T, 4.0 * r_sum * FOLD_S
    big_l = -math.log(s)
    x = (big_l - LINE_L_FIRST) * LINE_L_PER_UNIT
    if 0.0 <= x < LINE_LOG_STARTS.size - 1:
        k = int(x)
        t0 = LINE_LOG_STARTS[k]
        t = t0 + (x - k) * (LINE_LOG_STARTS[k + 1] - t0)
    else:
        t = big_l + math.log(big_l)
    t = _halley_line_log(t, big_l)
    return t, alpha / (t - 1.0)


@njit(cache=True, inline="always")
def line_contact_compression(alpha, r_sum):
    """q = P / (pi E* L) of two parallel cylinders pressed by ``alpha`` (``line_contact_solve``)."""
    return line_contact_solve(alpha, r_sum)[1]


@njit(cache=True, inline="always")
def line_contact_force(alpha, e_star, thickness, r_sum):
    """Elastic force and incremental stiffness dF/dalpha of a disk line contact, from one solve:
    F = pi E* L q and dalpha/dq = ln(4 r_sum / q) - 2 = t - 2."""
    t, q = line_contact_solve(alpha, r_sum)
    scale = math.pi * e_star * thickness
    slope = t - 2.0
    return scale * q, scale / slope if slope > 1e-12 else scale * 1e12


@njit(cache=True)
def viscous_restitution_force(f_elastic, k_incremental, alpha_dot, gamma, m_star):
    """F_el + gamma sqrt(m* dF_el/dalpha) alpha_dot, clamped at zero.

    For Hertz, sqrt(dF/dalpha) ~ alpha^(1/4): LIGGGHTS' ``coefficientRestitution`` and LAMMPS'
    ``damping coeff_restitution`` form, under which the restitution is the same at every
    impact speed (the ODE has no speed scale); gamma is fitted to the target in units.py.
    """
    f = f_elastic + gamma * math.sqrt(m_star * k_incremental) * alpha_dot
    return f if f > 0.0 else 0.0


@njit(cache=True)
def rolling_torque(torque, omega_rel, dt, k_roll, cap):
    """Elastic-plastic rolling resistance (LIGGGHTS ``epsd2``): the torque spring advances by
    -k_r omega_rel dt and is capped at mu_r R* F_n. Returns the new torque (on particle i)."""
    torque = torque - k_roll * omega_rel * dt
    if torque > cap:
        return cap
    if torque < -cap:
        return -cap
    return torque


@njit(cache=True, inline="always")
def plate_spring_force(xi_x, xi_y, vx, vy, dt, kp, cp, cap):
    """Static face friction of the front and back plates (Cundall & Strack, as between the
    particles, with the spring a vector in the plates' plane): the elastic displacement xi
    advances by v dt; F = -k_p xi. Past the Coulomb limit |F| = cap the particle slides: the
    spring is cut back along itself to |k_p xi| = cap and F = -cap xi / |xi|. Below it the
    particle sticks, and a dashpot -c_p v damps the spring's ringing, F kept within the cap.
    Returns (F_x, F_y, new xi_x, new xi_y). No slip speed and no drag: at rest under a force
    below the cap the spring holds the particle still."""
    xi_x = xi_x + vx * dt
    xi_y = xi_y + vy * dt
    fx = -kp * xi_x
    fy = -kp * xi_y
    f2 = fx * fx + fy * fy
    cap2 = cap * cap
    if f2 > cap2:
        s = cap / math.sqrt(f2)
        return fx * s, fy * s, xi_x * s, xi_y * s
    fx -= cp * vx
    fy -= cp * vy
    f2 = fx * fx + fy * fy
    if f2 > cap2:
        s = cap / math.sqrt(f2)
        fx *= s
        fy *= s
    return fx, fy, xi_x, xi_y
