"""Automatic time step from the material: the Hertz contact time and the Rayleigh time (SPEC 3)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .. import materials as mat

# Chosen by the work-precision study (`snakemake -j2 verify`, README "Time step"): the cheapest
# fraction whose time-step errors stay below 1 % on the binary collision and below the
# seed-to-seed standard error of the discharge rate.
DEFAULT_SAFETY = 0.2


@dataclass(frozen=True)
class TimeStepReport:
    dt: float
    safety: float
    hertz_time: float     # shortest Hertz contact time over the pairs the scene can form
    rayleigh_time: float  # Rayleigh time of the smallest particle
    impact_speed: float

    @property
    def limiting(self) -> str:
        return "hertz" if self.hertz_time < self.rayleigh_time else "rayleigh"


def auto_time_step(radii, masses, youngs, poisson, density, impact_speed, safety=DEFAULT_SAFETY,
                   wall_youngs=math.inf, wall_poisson=0.0, with_walls=True) -> TimeStepReport:
    """safety * min(Hertz contact time at impact_speed over all size pairs (and walls), Rayleigh).

    ``radii``/``masses`` are the distinct particle sizes of the scene.
    """
    e_pp = mat.effective_modulus(youngs, poisson, youngs, poisson)
    e_pw = mat.effective_modulus(youngs, poisson, wall_youngs, wall_poisson)
    times = []
    for a, (ra, ma) in enumerate(zip(radii, masses)):
        for rb, mb in list(zip(radii, masses))[a:]:
            times.append(mat.hertz_contact_time(mat.effective_mass(ma, mb),
                                                mat.effective_radius(ra, rb), e_pp, impact_speed))
        if with_walls:
            times.append(mat.hertz_contact_time(ma, ra, e_pw, impact_speed))
    t_h = min(times)
    t_r = mat.rayleigh_time(min(radii), density, youngs, poisson)
    return TimeStepReport(safety * min(t_h, t_r), safety, t_h, t_r, impact_speed)
