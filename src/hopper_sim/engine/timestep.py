"""Automatic time step from the material: the Hertz contact time and the Rayleigh time (docs/model.md#time-step)."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from .. import materials as mat
from ..errors import ParameterError

# Chosen by the work-precision study (`snakemake -j2 verify`, docs/model.md#time-step): the cheapest
# fraction whose time-step errors stay below 1 % on the binary collision and below the
# seed-to-seed standard error of the discharge rate.
DEFAULT_SAFETY = 0.2


@dataclass(frozen=True)
class TimeStepReport:
    dt: float
    safety: float
    hertz_time: float     # shortest elastic contact time over the pairs the scene can form
                          # (Hertz for spheres, the line contact for disks)
    rayleigh_time: float  # Rayleigh time of the smallest particle
    impact_speed: float


def auto_time_step(radii, masses, youngs, poisson, density, impact_speed, safety=DEFAULT_SAFETY,
                   wall_youngs=math.inf, wall_poisson=0.0, with_walls=True, shape="sphere",
                   thickness=None) -> TimeStepReport:
    """safety * min(elastic contact time at impact_speed over all size pairs (and walls),
    Rayleigh time). Spheres: Hertz's closed form; disks: the line contact's (materials.py).

    ``radii``/``masses`` are the distinct particle sizes of the scene.
    """
    e_pp = mat.effective_modulus(youngs, poisson, youngs, poisson)
    e_pw = mat.effective_modulus(youngs, poisson, wall_youngs, wall_poisson)

    def contact_time(m_star, r1, r2, e_star):
        if shape == "disk":
            r_sum = r1 if r2 is None else r1 + r2
            return mat.line_contact_time(m_star, r_sum, e_star, thickness, impact_speed)
        r_star = r1 if r2 is None else mat.effective_radius(r1, r2)
        return mat.hertz_contact_time(m_star, r_star, e_star, impact_speed)

    radii, masses = np.asarray(radii, float), np.asarray(masses, float)
    order = np.argsort(radii, kind="stable")
    if np.all(np.diff(masses[order]) >= 0):
        # One density: the mass grows with the radius (as r^3, or r^2 for disks of one
        # thickness), and with it m*^2 / R* for Hertz and m* for the line contact, so every
        # contact time grows with both radii: the shortest is the smallest size's, with itself
        # and with a wall. A size spread has as many sizes as particles: all pairs would be
        # N^2 / 2 contact times.
        radii, masses = radii[order[:1]], masses[order[:1]]
    times = []
    for a, (ra, ma) in enumerate(zip(radii, masses)):
        for rb, mb in list(zip(radii, masses))[a:]:
            times.append(contact_time(mat.effective_mass(ma, mb), ra, rb, e_pp))
        if with_walls:
            times.append(contact_time(ma, ra, None, e_pw))
    t_h = min(times)
    t_r = mat.rayleigh_time(min(radii), density, youngs, poisson)
    return TimeStepReport(safety * min(t_h, t_r), safety, t_h, t_r, impact_speed)


# A user's dt must resolve a contact in a few steps: at most this fraction of the shorter of the
# contact time and the Rayleigh time (explicit schemes go unstable near a third of a period).
STABILITY_FRACTION = 0.5


def check_user_dt(dt, report: TimeStepReport, stacklevel=1):
    """A user's dt above the stability limit is refused, one above twice the automatic step is
    warned about; the engine and the scene check both call this before anything runs. The
    warning points ``stacklevel`` frames above the caller (1: the caller itself)."""
    limit = STABILITY_FRACTION * min(report.hertz_time, report.rayleigh_time)
    if dt > limit:
        raise ParameterError(
            f"dt = {dt:.3g} s is above the stability limit {limit:.3g} s "
            f"({STABILITY_FRACTION} x min(Hertz contact time {report.hertz_time:.3g} s at "
            f"{report.impact_speed:g} m/s, Rayleigh time {report.rayleigh_time:.3g} s)); allowed: dt <= "
            f"{limit:.3g} s, recommended {report.dt:.3g} s")
    if dt > 2 * report.dt:
        warnings.warn(f"dt = {dt:.3g} s is more than twice the automatic {report.dt:.3g} s "
                      f"(safety {report.safety}): expect errors above 1 % on contacts",
                      stacklevel=stacklevel + 1)
