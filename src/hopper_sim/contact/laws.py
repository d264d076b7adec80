"""Contact laws as small numba functions, one job each (docs/model.md#contact-laws).

Sign conventions: ``alpha`` > 0 is the overlap, ``alpha_dot`` > 0 a closing normal velocity,
the returned normal force is repulsive and never negative.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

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


@njit(cache=True)
def line_contact_solve(alpha, r_sum):
    """(t, q): t = ln(4 r_sum / q) and q = P / (pi E* L) of a line contact pressed by ``alpha``
    (Johnson, Contact Mechanics, eq. 5.36, two bodies of one material:
    alpha = q (ln(4 r_sum / q) - 1), r_sum = R1 + R2; a flat wall: r_sum = R of the disk, see
    docs/model.md#disks), to round-off.

    The logarithm's length scale is each body's own radius: the approach is that of the
    centres. With t, alpha / (4 r_sum) = e^-t (t - 1): the root of f(t) = t - ln(t - 1) - L,
    L = ln(4 r_sum / alpha), by Halley's method (``_halley_line_log``) from L + ln L, the root
    t* = L + ln(t* - 1) to first order (within 0.15 of it up to alpha = 0.4 r_sum, and above 2
    for every L > 2, so the step never meets f' = 0 at t = 2; two to four steps). Then
    q = 4 r_sum e^-t = alpha / (t - 1) by the relation itself, which saves the exponential.
    Past t = 2 (alpha > 0.54 r_sum, far beyond any overlap a run accepts) the relation folds
    back: t and q are held at the fold. ``line_contact_force`` reads its table instead where
    the table reaches; this serves the rest, and builds the table.
    """
    s = alpha / (4.0 * r_sum)
    if s >= FOLD_S:
        return FOLD_T, 4.0 * r_sum * FOLD_S
    if s <= 0.0:
        return math.inf, 0.0
    big_l = -math.log(s)
    t = _halley_line_log(big_l + math.log(big_l), big_l)
    return t, alpha / (t - 1.0)


@njit(cache=True)
def line_contact_compression(alpha, r_sum):
    """q = P / (pi E* L) of two parallel cylinders pressed by ``alpha`` (``line_contact_solve``)."""
    return line_contact_solve(alpha, r_sum)[1]


@intrinsic
def _float_bits(typingctx, x):
    """The IEEE 754 bits of a float64 as an int64 (one register move)."""
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return sig, codegen


# The line contact's table (``line_contact_force``), in s = alpha / (4 r_sum) = e^-L: the
# binades [2^(-5-j), 2^(-4-j)), j = 0 ... LINE_BINADES - 1 (alpha from 0.25 r_sum down to an
# approach of 2^-62 r_sum, a contact's first touch), each cut into 2^LINE_INTERVAL_BITS equal
# intervals of s, so that the float's own exponent and mantissa bits give the interval and the
# position in it: no logarithm. On each interval, the cubic Hermite interpolants of
# A = 1 / (t - 1) (the force F = pi E* L alpha A) and P = 1 / (t - 2) (the stiffness
# dF/dalpha = pi E* L P), from their values and slopes at its ends: within 4.7e-12 of the exact
# solve, relative, force and stiffness (``line_table_error_bound``). 60 x 256 intervals of 64
# bytes: a run's contacts, within a few binades, read a small part of it.
LINE_BINADES = 60
LINE_INTERVAL_BITS = 8
LINE_TOP_EXPONENT = 1023 - 5  # the biased exponent of the deepest binade, s in [2^-5, 2^-4)
MANTISSA_BITS = 52
POSITION_BITS = MANTISSA_BITS - LINE_INTERVAL_BITS  # the mantissa's bits below the index
POSITION_UNIT = 2.0**-POSITION_BITS  # their unit, in u


def _line_t(s):
    """t of the line contact at s = alpha / (4 r_sum), to round-off (pure Python, math.log,
    the C library's, as the compiled code calls it: the same table on every machine)."""
    big_l = -math.log(s)
    return _halley_line_log.py_func(big_l + math.log(big_l), big_l)


def _line_table():
    """(rows, 8): per interval the coefficients c0 ... c3 of A then of P in the position
    u = (s - s_m) / h in [0, 1) within it, f = c0 + u (c1 + u (c2 + u c3)), rows in the order
    of the binades, each from its smaller s up (as its mantissa bits count). With
    dt/dL = (t - 1) / (t - 2): dA/dL = -A P, dP/dL = -P^2 (1 + P), and d/ds = -(1/s) d/dL."""
    n = 2**LINE_INTERVAL_BITS
    rows = np.zeros((LINE_BINADES * n, 8))
    k = 0
    for j in range(LINE_BINADES):
        lo = 2.0 ** (-5 - j)
        ends = [lo * (1.0 + m / n) for m in range(n + 1)]
        vals = []
        for s in ends:
            t = _line_t(s)
            a, p = 1.0 / (t - 1.0), 1.0 / (t - 2.0)
            # slopes per unit of s: d/ds = -(1/s) d/dL
            vals.append((a, a * p / s, p, p * p * (1.0 + p) / s))
        h = lo / n
        for m in range(n):
            # u = (s - s_m) / h within [s_m, s_m + h)
            (a0, da0, p0, dp0), (a1, da1, p1, dp1) = vals[m], vals[m + 1]
            for col, (f0, d0, f1, d1) in ((0, (a0, da0, a1, da1)), (4, (p0, dp0, p1, dp1))):
                d0, d1 = h * d0, h * d1
                rows[k, col:col + 4] = (f0, d0, 3.0 * (f1 - f0) - 2.0 * d0 - d1,
                                        2.0 * (f0 - f1) + d0 + d1)
            k += 1
    return rows


def _poly_d(c):
    """D = d/dL of a polynomial in P (coefficients from P^0), with dP/dL = -P^2 - P^3."""
    out = [0.0] * (len(c) + 2)
    for k in range(1, len(c)):
        out[k + 1] -= k * c[k]
        out[k + 2] -= k * c[k]
    return out


def _line_fourth_derivatives():
    """(R_A, R_P): polynomials in P with s^4 d^4A/ds^4 = A R_A(P) and s^4 d^4P/ds^4 = R_P(P),
    from d^4/ds^4 = s^-4 D (D + 1) (D + 2) (D + 3) (D = d/dL, s = e^-L) and D A = -A P."""
    p_d = [[0.0, 1.0]]      # D^n P
    a_d = [[1.0]]           # D^n A / A: D(A Q) = A (D Q - P Q)
    for _ in range(4):
        p_d.append(_poly_d(p_d[-1]))
        q = a_d[-1]
        dq = _poly_d(q)
        a_d.append([x - (q[k - 1] if 0 < k <= len(q) else 0.0) for k, x in enumerate(dq + [0.0])])

    def falling(ds):
        out = [0.0] * max(len(d) for d in ds)
        for w, d in zip((6.0, 11.0, 6.0, 1.0), ds[1:]):
            for k, x in enumerate(d):
                out[k] += w * x
        return out
    return falling(a_d), falling(p_d)


def line_table_error_bound():
    """(force, stiffness): the largest relative error of the table's cubics over all its
    intervals, from the Hermite cubic's remainder h^4 / 384 max|f''''| (de Boor, A Practical
    Guide to Splines, ch. II). On an interval [s0, s0 + h], |s^4 f''''| is bounded by the sum
    of |coefficient| P_max^k of ``_line_fourth_derivatives`` (P and A grow with s, so P_max and
    A_max are at the interval's larger end), s^-4 by s0^-4, and f by its value at the smaller
    end: a bound, not an estimate."""
    r_a, r_p = _line_fourth_derivatives()
    worst_a = worst_p = 0.0
    n = 2**LINE_INTERVAL_BITS
    for j in range(LINE_BINADES):
        lo = 2.0 ** (-5 - j)
        ends = [lo * (1.0 + m / n) for m in range(n + 1)]
        ts = [_line_t(s) for s in ends]
        for m in range(n):
            p_min, p_max = 1.0 / (ts[m] - 2.0), 1.0 / (ts[m + 1] - 2.0)
            a_min, a_max = 1.0 / (ts[m] - 1.0), 1.0 / (ts[m + 1] - 1.0)
            c = (1.0 / (n * (1.0 + m / n))) ** 4 / 384.0  # (h / s0)^4 / 384
            worst_a = max(worst_a, c * sum(abs(x) * p_max**k for k, x in enumerate(r_a))
                          * a_max / a_min)
            worst_p = max(worst_p, c * sum(abs(x) * p_max**k for k, x in enumerate(r_p)) / p_min)
    return worst_a, worst_p


LINE_TABLE = _line_table()
LINE_COEFFICIENTS = LINE_TABLE.ravel()  # (flat: one index, no row view per contact)


@njit(cache=True, inline="always")
def line_contact_force(alpha, e_star, thickness, r_sum):
    """Elastic force and incremental stiffness dF/dalpha of a disk line contact: F = pi E* L q
    and dalpha/dq = ln(4 r_sum / q) - 2 = t - 2, with q = alpha / (t - 1) (``line_contact_solve``).
    Where the table above reaches (alpha below 0.25 r_sum, above 2^-62 r_sum): s = alpha /
    (4 r_sum), its binade and interval from its bits and two cubics, within 4.7e-12 of the
    exact solve (``line_table_error_bound``); elsewhere the exact solve."""
    scale = math.pi * e_star * thickness
    s = alpha / (4.0 * r_sum)
    bits = _float_bits(s)
    j = LINE_TOP_EXPONENT - (bits >> MANTISSA_BITS)  # s >= 0: no sign bit
    if 0 <= j < LINE_BINADES:
        mantissa = bits & ((1 << MANTISSA_BITS) - 1)
        o = ((j << LINE_INTERVAL_BITS) + (mantissa >> POSITION_BITS)) * 8
        u = (mantissa & ((1 << POSITION_BITS) - 1)) * POSITION_UNIT
        c = LINE_COEFFICIENTS
        a = c[o] + u * (c[o + 1] + u * (c[o + 2] + u * c[o + 3]))
        p = c[o + 4] + u * (c[o + 5] + u * (c[o + 6] + u * c[o + 7]))
        return scale * alpha * a, scale * p
    t, q = line_contact_solve(alpha, r_sum)
    slope = t - 2.0
    return scale * q, scale / slope if slope > 1e-12 else scale * 1e12


@njit(cache=True)
def line_contact_forces(alpha, e_star, thickness, r_sum):
    """``line_contact_force``'s elastic force at each overlap of the array ``alpha`` (``r_sum``
    an array alike): the same bits as the step's, for pictures of frames."""
    out = np.empty(alpha.size)
    for k in range(alpha.size):
        out[k] = line_contact_force(alpha[k], e_star, thickness, r_sum[k])[0]
    return out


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
