"""Material algebra and the closed forms every contact law is checked against.

All SI units. A wall of infinite stiffness is written ``E = inf``; a flat wall has ``R = inf``.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ParameterError, check_range
from .memo import stored

HERTZ_TIME_COEFF = 2.868  # t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5) for a Hertz impact


def particle_mass_inertia(radius, density, shape="sphere", thickness=None):
    """Mass and moment of inertia about z: a sphere (thesis) or a disk of given thickness."""
    radius = np.asarray(radius, float)
    if shape == "sphere":
        m = 4.0 / 3.0 * math.pi * radius**3 * density
        return m, 0.4 * m * radius**2
    if shape == "disk":
        check_range("thickness", thickness, 0.0, None)
        m = math.pi * radius**2 * thickness * density
        return m, 0.5 * m * radius**2
    raise ParameterError(f"shape = {shape!r}: allowed 'sphere' or 'disk'")


def effective_modulus(e1: float, nu1: float, e2: float = math.inf, nu2: float = 0.0) -> float:
    """E* with 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2 (E2 = inf: rigid partner)."""
    inv = (1.0 - nu1 * nu1) / e1
    if math.isfinite(e2):
        inv += (1.0 - nu2 * nu2) / e2
    return 1.0 / inv


def effective_radius(r1: float, r2: float = math.inf) -> float:
    return r1 if not math.isfinite(r2) else r1 * r2 / (r1 + r2)


def effective_mass(m1: float, m2: float = math.inf) -> float:
    return m1 if not math.isfinite(m2) else m1 * m2 / (m1 + m2)


def hertz_stiffness(e_star: float, r_star: float) -> float:
    """k_n in F = k_n alpha^(3/2) (docs/model.md#departures: the sqrt(R*) the thesis' eq. 2.2 drops)."""
    return 4.0 / 3.0 * e_star * math.sqrt(r_star)


def hertz_contact_time(m_star: float, r_star: float, e_star: float, speed: float) -> float:
    return HERTZ_TIME_COEFF * (m_star**2 / (r_star * e_star**2 * speed)) ** 0.2


def hertz_max_overlap(m_star: float, r_star: float, e_star: float, speed: float) -> float:
    return (15.0 * m_star * speed**2 / (16.0 * e_star * math.sqrt(r_star))) ** 0.4


def hertz_max_force(m_star: float, r_star: float, e_star: float, speed: float) -> float:
    return hertz_stiffness(e_star, r_star) * hertz_max_overlap(m_star, r_star, e_star, speed) ** 1.5


def rayleigh_time(radius: float, density: float, youngs: float, poisson: float) -> float:
    """Rayleigh-wave crossing time pi R sqrt(rho/G) / (0.1631 nu + 0.8766)."""
    shear = youngs / (2.0 * (1.0 + poisson))
    return math.pi * radius * math.sqrt(density / shear) / (0.1631 * poisson + 0.8766)


def yield_overlap(yield_force: float, kn: float) -> float:
    return (yield_force / kn) ** (2.0 / 3.0)


def yield_velocity(yield_force: float, kn: float, m_star: float) -> float:
    """Impact speed at which a Hertz contact just reaches F_y: V_y = sqrt(4 F_y alpha_y / (5 m*))."""
    return math.sqrt(4.0 * yield_force * yield_overlap(yield_force, kn) / (5.0 * m_star))


def thornton_ning_restitution(impact_speed: float, v_yield: float) -> float:
    """Thornton & Ning (1998) closed-form normal restitution; 1 below the yield velocity."""
    if impact_speed <= v_yield:
        return 1.0
    r = v_yield / impact_speed
    return (
        math.sqrt(6.0 * math.sqrt(3.0) / 5.0)
        * math.sqrt(1.0 - r * r / 6.0)
        * (r / (r + 2.0 * math.sqrt(6.0 / 5.0 - r * r / 5.0))) ** 0.25
    )


def mindlin_stiffness_ratio(poisson: float) -> float:
    """k_t / k_n' = (1 - nu) / (1 - nu/2) (docs/model.md#tangential, eq. 2.10), k_n' the incremental normal stiffness."""
    return (1.0 - poisson) / (1.0 - 0.5 * poisson)


# Disks: Hertz's line contact of parallel cylinders of length L (Johnson, Contact Mechanics,
# eqs. 4.45 and 5.36), in the compression q = P / (pi E* L):
#   alpha = q (ln(4 r_sum / q) - 1),  r_sum = R1 + R2 (R for a flat wall).
# Work done on the contact W(q) = pi E* L q^2 (ln(4 r_sum / q) / 2 - 3/4) is closed form;
# the contact time is one quadrature of it.

def line_contact_approach(q: float, r_sum: float) -> float:
    return q * (math.log(4.0 * r_sum / q) - 1.0)


def line_contact_work(q: float, r_sum: float, e_star: float, thickness: float) -> float:
    return math.pi * e_star * thickness * q * q * (0.5 * math.log(4.0 * r_sum / q) - 0.75)


def _line_peak_compression(m_star, r_sum, e_star, thickness, speed):
    energy = 0.5 * m_star * speed**2
    q_fold = 4.0 * r_sum * math.exp(-2.0)
    if line_contact_work(q_fold, r_sum, e_star, thickness) <= energy:
        raise ParameterError(f"speed = {speed!r} m/s: the impact compresses the disks past the "
                             f"line-contact law's range (approach above 0.54 (R1 + R2)); allowed: "
                             f"a slower impact or a stiffer material (youngs)")
    from scipy.optimize import brentq  # here: a run whose contact time is stored never imports it

    return brentq(lambda q: line_contact_work(q, r_sum, e_star, thickness) - energy,
                  1e-300, q_fold, xtol=1e-300, rtol=1e-14)


def line_max_overlap(m_star, r_sum, e_star, thickness, speed) -> float:
    return line_contact_approach(_line_peak_compression(m_star, r_sum, e_star, thickness, speed),
                                 r_sum)


def line_max_force(m_star, r_sum, e_star, thickness, speed) -> float:
    return math.pi * e_star * thickness * _line_peak_compression(m_star, r_sum, e_star, thickness, speed)


@stored
def line_contact_time(m_star, r_sum, e_star, thickness, speed) -> float:
    """t_c = 2 int_0^q_max (d alpha / dq) dq / sqrt(v^2 - 2 W(q) / m*), with q = q_max (1 - s^2)
    to take out the square-root end point."""
    from scipy.integrate import quad

    q_max = _line_peak_compression(m_star, r_sum, e_star, thickness, speed)

    def integrand(s):
        q = q_max * (1.0 - s * s)
        if q <= 0.0:
            return 0.0
        left = speed**2 - 2.0 * line_contact_work(q, r_sum, e_star, thickness) / m_star
        return (math.log(4.0 * r_sum / q) - 2.0) * 2.0 * q_max * s / math.sqrt(max(left, 1e-300))

    return 2.0 * quad(integrand, 0.0, 1.0, epsabs=0.0, epsrel=1e-11, limit=400)[0]
