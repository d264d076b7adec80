"""Contact laws against closed forms (docs/model.md#contact-laws), through the single-contact laboratory."""

import math

import numpy as np
import pytest

from hopper_sim import materials as mat
from hopper_sim.collide import calibrated, collide, damping_for_restitution, yield_force_for_restitution
from hopper_sim.engine.simulation import ContactModel, particle_mass_inertia

D = 0.00602
R = D / 2
M = float(particle_mass_inertia(R, 1035.0)[0])


def frictionless(**kw):
    return ContactModel(friction=0.0, wall_friction=0.0, **kw)


@pytest.mark.parametrize("wall", [False, True])
@pytest.mark.parametrize("speed", [0.01, 0.1, 1.0, 2.0])
def test_undamped_hertz_contact_time_overlap_force(speed, wall):
    c = frictionless(model="elastic")
    res = collide(c, D, speed=speed, wall=wall)  # the automatic dt of a scene
    m_star, r_star, e_star = (M, R, c.e_star_pw) if wall else (M / 2, R / 2, c.e_star_pp)
    assert res.contact_time == pytest.approx(mat.hertz_contact_time(m_star, r_star, e_star, speed), rel=0.01)
    assert res.max_overlap == pytest.approx(mat.hertz_max_overlap(m_star, r_star, e_star, speed), rel=0.01)
    # The force peak is sampled (a parabola through three steps): at the scene's ~10 steps per
    # contact it is within 2 %, at 50 steps within 0.1 %.
    assert res.max_force == pytest.approx(mat.hertz_max_force(m_star, r_star, e_star, speed), rel=0.02)
    fine = collide(c, D, speed=speed, wall=wall, steps_per_contact=50)
    assert fine.max_force == pytest.approx(mat.hertz_max_force(m_star, r_star, e_star, speed), rel=1e-3)
    assert res.restitution == pytest.approx(1.0, abs=0.01)  # the default dt's accuracy (docs/model.md#time-step)


def test_unequal_sizes_use_effective_mass_and_radius():
    c = frictionless(model="elastic")
    res = collide(c, 0.0077, 0.00602, speed=0.5)
    m1 = float(particle_mass_inertia(0.00385, 1035.0)[0])
    m_star, r_star = mat.effective_mass(m1, M), mat.effective_radius(0.00385, R)
    assert res.contact_time == pytest.approx(mat.hertz_contact_time(m_star, r_star, c.e_star_pp, 0.5), rel=0.01)


def test_elastic_restitution_falls_as_a_power_law_of_speed():
    # F = k a^1.5 + beta a a_dot: the damping-to-stiffness ratio scales as beta v^(3/5), so
    # e depends on beta v^(3/5) alone, and 1 - e ~ v^(3/5) for weak damping.
    c = frictionless(model="elastic", damping=20.0)
    speeds = np.array([0.01, 0.03, 0.1, 0.3, 1.0])
    e = np.array([collide(c, D, speed=v, steps_per_contact=300).restitution for v in speeds])
    assert np.all(np.diff(e) < 0)
    slope = np.polyfit(np.log(speeds), np.log(1 - e), 1)[0]
    assert slope == pytest.approx(0.6, abs=0.03)
    # Exact collapse: (beta, v) and (beta * 2^(3/5), v / 2) give the same restitution.
    c2 = frictionless(model="elastic", damping=1500.0)
    c3 = frictionless(model="elastic", damping=1500.0 * 2 ** 0.6)
    e_a = collide(c2, D, speed=1.0, steps_per_contact=400).restitution
    e_b = collide(c3, D, speed=0.5, steps_per_contact=400).restitution
    assert e_a == pytest.approx(e_b, rel=2e-3)


@pytest.mark.parametrize("wall", [False, True])
@pytest.mark.parametrize("ratio", [1.0, 2.0, 5.0, 20.0, 100.0])
def test_thornton_ning_restitution_closed_form(ratio, wall):
    c = frictionless(model="plastic")
    m_star, r_star, e_star = (M, R, c.e_star_pw) if wall else (M / 2, R / 2, c.e_star_pp)
    kn = mat.hertz_stiffness(e_star, r_star)
    v_y = 0.01
    f_y = (5.0 * m_star * v_y**2 * kn ** (2 / 3) / 4.0) ** 0.6
    assert mat.yield_velocity(f_y, kn, m_star) == pytest.approx(v_y, rel=1e-12)
    cp = frictionless(model="plastic", yield_force=f_y)
    res = collide(cp, D, speed=ratio * v_y, wall=wall, steps_per_contact=300)
    assert res.restitution == pytest.approx(mat.thornton_ning_restitution(ratio * v_y, v_y), rel=0.02)


def test_plastic_law_is_hertz_below_yield():
    c = frictionless(model="plastic", yield_force=10.0)
    res = collide(c, D, speed=0.3)
    assert res.restitution == pytest.approx(1.0, abs=0.01)  # the default dt's accuracy (docs/model.md#time-step)
    assert res.max_overlap == pytest.approx(mat.hertz_max_overlap(M / 2, R / 2, c.e_star_pp, 0.3), rel=0.01)


def test_plastic_loading_state_matches_thornton_ning_equations():
    """The one-power form of the loading branch against eqs. 2.6 and 2.8 as the thesis writes
    them, over overlaps from yield to a thousand times the yield overlap; and the unloading
    curve it sets up passes through (alpha_max, F_max) and reaches zero at alpha_p."""
    from hopper_sim.contact.laws import PL_ALPHA_P, PL_K_UNLOAD, thornton_ning_force
    kn, f_y = 2.7e5, 0.012
    alpha_y = (f_y / kn) ** (2 / 3)
    for a in alpha_y * np.geomspace(1.0 + 1e-9, 1e3, 60):
        f_max = f_y + 1.5 * f_y / alpha_y * (a - alpha_y)
        r_bar = f_y / f_max * ((2 * f_max + f_y) / (3 * f_y)) ** 1.5
        k_unload = kn * math.sqrt(r_bar)
        alpha_p = a - (f_max / k_unload) ** (2 / 3)
        hist = np.zeros((1, 3))

        def force(alpha):
            return thornton_ning_force(alpha, kn * alpha ** 1.5, kn, f_y, hist, 0)
        assert force(a) == pytest.approx(f_max, rel=1e-13)
        assert hist[0, PL_K_UNLOAD] == pytest.approx(k_unload, rel=1e-13)
        assert hist[0, PL_ALPHA_P] == pytest.approx(alpha_p, rel=1e-12, abs=1e-15 * a)
        assert force(a * (1 - 1e-12)) == pytest.approx(f_max, rel=1e-9)
        assert force(hist[0, PL_ALPHA_P]) == 0.0


@pytest.mark.parametrize("model", ["elastic", "plastic"])
def test_target_restitution_is_reached(model):
    c = calibrated(frictionless(model=model), 0.7, 0.5)
    assert collide(c, D, speed=0.5, steps_per_contact=400).restitution == pytest.approx(0.7, abs=2e-3)
    # A lower target needs more dissipation.
    if model == "elastic":
        assert damping_for_restitution(c, 0.5, 0.5) > c.damping
    else:
        assert yield_force_for_restitution(c, 0.5, 0.5) < c.yield_force


def test_oblique_impact_gross_sliding_spin():
    # Sphere on a rigid wall, sliding throughout: omega = (5/2) mu (1 + e) v_n / r.
    mu = 0.2
    c = ContactModel(model="elastic", friction=mu, wall_friction=mu, youngs=4.8e8)
    speed, angle = 0.2, 75.0
    res = collide(c, D, speed=speed, angle=angle, wall=True, steps_per_contact=400)
    v_n = speed * math.cos(math.radians(angle))
    expected = 2.5 * mu * (1 + res.restitution) * v_n / R
    assert abs(res.angular_velocity) == pytest.approx(expected, rel=0.02)
    # Walton's tangential coefficient -v_t'/v_t at the contact point: -1 + (7/2) mu (1 + e) v_n / v_t.
    v_t = speed * math.sin(math.radians(angle))
    assert res.tangential_restitution == pytest.approx(-1 + 3.5 * mu * (1 + res.restitution) * v_n / v_t, rel=0.02)


def test_oblique_impact_sticking_regime_reverses_less_spin():
    # Well below gross sliding the contact sticks and rolls: the spin is bounded by the rolling
    # value v_t / r, not by the sliding formula.
    c = ContactModel(model="elastic", friction=1.0, wall_friction=1.0, youngs=4.8e8)
    speed, angle = 0.2, 20.0
    res = collide(c, D, speed=speed, angle=angle, wall=True, steps_per_contact=400)
    v_t = speed * math.sin(math.radians(angle))
    assert abs(res.angular_velocity) <= 1.05 * v_t / R
    assert abs(res.angular_velocity) < 2.5 * 1.0 * 2 * speed * math.cos(math.radians(angle)) / R


def test_rayleigh_and_hertz_times_match_spec_figures():
    c = ContactModel()
    assert mat.hertz_contact_time(M / 2, R / 2, c.e_star_pp, 1.0) == pytest.approx(5.4e-4, rel=0.02)
    assert mat.rayleigh_time(R, 1035.0, 4.8e6, 0.5) == pytest.approx(2.5e-4, rel=0.02)


def test_thornton_ning_closed_form_limits():
    assert mat.thornton_ning_restitution(1.0, 1.0) == pytest.approx(1.0)
    # High-speed limit: e -> 1.185 (V_y / V_i)^(1/4)
    assert mat.thornton_ning_restitution(1e4, 1.0) == pytest.approx(1.185 * 1e-1, rel=0.01)
