"""How a stopped flow is set going again (docs/model.md#jam-rules): kick, tap or none, and the bound on both.

- ``kick`` (the thesis' method): every kicked particle gets the same speed in a direction of its
  own, drawn at random;
- ``tap``: every particle in the hopper gets the same velocity pulse at once, as a blow on the
  hopper gives it (the experiment's pendulum). Giving the grains +dv while the walls stay is, in
  the hopper's frame, the walls jumping by -dv under grains at rest: a coherent impulse;
- ``none``: no release; the run ends at its first jam (jam-probability studies).

Escalation: after a release that freed nothing the next is ``growth`` times stronger, up to the
speed cap. Whatever the speed, a release never adds more kinetic energy than ``max_energy`` times
the energy that lifts the remaining bed by one mean particle diameter, M g d (a tap of that energy
throws a resting bed up by max_energy diameters): the bed is shaken, never fluidised. Each release
records the speed it used, the impulse it gave (kg m/s) and the kinetic energy it added.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..thesis import STANDARD_GRAVITY

KICK, TAP, NONE = "kick", "tap", "none"


@dataclass(frozen=True)
class Release:
    """What one release did."""
    speed: float          # m/s given to each particle
    impulse: tuple        # (px, py), kg m/s, summed over the particles
    energy: float         # J of kinetic energy added
    energy_fraction: float  # energy / (M g d) of the remaining bed


@dataclass(frozen=True)
class ReleasePolicy:
    kind: str
    speed: float          # m/s of the first release of a jam
    growth: float         # factor after each release that freed nothing
    speed_max: float      # m/s cap
    max_energy: float     # cap on the added energy, in units of M g d
    tap_angle: float = 0.0  # degrees from the upward vertical towards +x (taps)
    gravity: float = STANDARD_GRAVITY

    @classmethod
    def from_config(cls, jam, gravity=STANDARD_GRAVITY):
        if jam["release"] == TAP:
            return cls(TAP, jam["tap_speed"], jam["tap_growth"], jam["tap_speed_max"],
                       jam["max_energy"], jam["tap_angle"], gravity)
        return cls(jam["release"], jam["kick_speed"], jam["kick_growth"], jam["kick_speed_max"],
                   jam["max_energy"], 0.0, gravity)

    def nominal_speed(self, failed: int) -> float:
        """The speed of the release after ``failed`` releases in a row that freed nothing."""
        return min(self.speed * self.growth ** failed, max(self.speed_max, self.speed))

    def energy_scale(self, mass, radius) -> float:
        """M g d of the particles given: the energy that lifts them by one mean diameter."""
        return float(np.sum(mass)) * self.gravity * 2.0 * float(np.mean(radius))

    def directions(self, n, rng) -> np.ndarray:
        """Unit vectors, one per particle: the same for a tap, random for a kick."""
        if self.kind == TAP:
            a = math.radians(self.tap_angle)
            return np.broadcast_to(np.array([math.sin(a), math.cos(a)]), (n, 2))
        phi = rng.uniform(0.0, 2 * math.pi, n)
        return np.column_stack([np.cos(phi), np.sin(phi)])

    def apply(self, vel, mass, failed, rng, scale) -> Release:
        """Add the release to ``vel`` (n x 2, changed in place) of particles of ``mass``, ``scale``
        being M g d of the bed (``energy_scale`` of every particle left).

        The speed is the nominal one unless that would add more than ``max_energy`` M g d; then
        it is the speed s that adds exactly that: 1/2 M s^2 + s B = E_max, B = sum m v . e."""
        if self.kind == NONE:
            raise ValueError("jam.release = 'none' releases nothing; the run ends at the jam")
        e = self.directions(len(mass), rng)
        m = np.asarray(mass, float)
        big_m = float(m.sum())
        b = float(np.sum(m * np.einsum("ij,ij->i", vel, e)))
        e_max = self.max_energy * scale
        s = self.nominal_speed(failed)
        if 0.5 * big_m * s * s + s * b > e_max:
            s = (-b + math.sqrt(b * b + 2.0 * big_m * e_max)) / big_m
        before = 0.5 * float(np.sum(m * np.einsum("ij,ij->i", vel, vel)))
        dv = s * e
        vel += dv
        after = 0.5 * float(np.sum(m * np.einsum("ij,ij->i", vel, vel)))
        impulse = tuple(float(x) for x in (m[:, None] * dv).sum(axis=0))
        return Release(s, impulse, after - before, (after - before) / scale)
