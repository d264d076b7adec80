"""Material algebra and the closed forms every contact law is checked against.

All SI units. A wall of infinite stiffness is written ``E = inf``; a flat wall has ``R = inf``.
"""

from __future__ import annotations

import math

HERTZ_TIME_COEFF = 2.868  # t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5) for a Hertz impact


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
    """k_n in F = k_n alpha^(3/2) (SPEC 2: the sqrt(R*) the thesis' eq. 2.2 drops)."""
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
    """k_t / k_n' = (1 - nu) / (1 - nu/2) (SPEC 2, eq. 2.10), k_n' the incremental normal stiffness."""
    return (1.0 - poisson) / (1.0 - 0.5 * poisson)
