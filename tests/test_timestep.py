"""The automatic time step over a scene's sizes: the shortest contact time is the smallest
size's (with itself, and with a wall), which a size spread's thousands of sizes must not cost
N^2 / 2 contact times to find."""

import math

import numpy as np
import pytest

from hopper_sim import materials as mat
from hopper_sim.engine.simulation import particle_mass_inertia
from hopper_sim.engine.timestep import auto_time_step


@pytest.mark.parametrize("shape, thickness", [("sphere", None), ("disk", 0.0032)])
def test_the_shortest_contact_time_is_the_smallest_sizes_as_over_every_pair(shape, thickness):
    radii = np.random.default_rng(0).uniform(0.002, 0.004, 12)
    masses, _ = particle_mass_inertia(radii, 1035.0, shape, thickness)
    e_pp = mat.effective_modulus(4.8e6, 0.45, 4.8e6, 0.45)
    e_pw = mat.effective_modulus(4.8e6, 0.45, math.inf, 0.0)

    def contact_time(m_star, r1, r2, e_star):
        if shape == "disk":
            return mat.line_contact_time(m_star, r1 if r2 is None else r1 + r2, e_star, thickness, 1.0)
        return mat.hertz_contact_time(m_star, r1 if r2 is None else mat.effective_radius(r1, r2), e_star, 1.0)

    brute = min([contact_time(mat.effective_mass(ma, mb), ra, rb, e_pp)
                 for ra, ma in zip(radii, masses) for rb, mb in zip(radii, masses)]
                + [contact_time(m, r, None, e_pw) for r, m in zip(radii, masses)])
    rep = auto_time_step(radii, masses, 4.8e6, 0.45, 1035.0, 1.0, 0.2, shape=shape, thickness=thickness)
    assert rep.hertz_time == brute


def test_a_size_spread_of_a_full_hopper_resolves_in_a_moment():
    from hopper_sim.scene import config as scene_config

    cfg = scene_config.resolve({}, ["particles.spread=0.1", "particles.shape=disk", "material.model=elastic"])
    assert cfg["particles"]["spread"] == 0.1  # resolving checked the time step over 8750 sizes
