"""Synthetic photoelasticity (figures.photoelastic) against closed forms: a disk under diametral
compression (Hertz's stress field, its isochromatic fringes, their count growing linearly with
the load), G^2 growing with the force, and the picture of a frame."""

import math

import numpy as np
import pytest

from hopper_sim.figures import photoelastic as pe

R, T, P = 0.004, 0.0032, 0.5  # m, m, N
D = 2 * R


def diametral(px, py, force=P):
    """Hertz's closed form for forces at (0, R) and (0, -R) (Frocht vol. 2, ch. 6)."""
    r1 = px ** 2 + (R - py) ** 2
    r2 = px ** 2 + (R + py) ** 2
    k = -2 * force / (math.pi * T)
    sxx = k * ((R - py) * px ** 2 / r1 ** 2 + (R + py) * px ** 2 / r2 ** 2 - 1 / D)
    syy = k * ((R - py) ** 3 / r1 ** 2 + (R + py) ** 3 / r2 ** 2 - 1 / D)
    sxy = -k * ((R - py) ** 2 * px / r1 ** 2 - (R + py) ** 2 * px / r2 ** 2)
    return sxx, syy, sxy


LOADS = ([(0.0, R), (0.0, -R)], [P, P])


def test_two_opposite_loads_give_hertz_s_stress_field():
    rng = np.random.default_rng(0)
    r, a = 0.95 * R * np.sqrt(rng.uniform(size=500)), rng.uniform(0, 2 * math.pi, 500)
    px, py = r * np.cos(a), r * np.sin(a)
    got = pe.disk_stress(px, py, (0.0, 0.0), R, T, *LOADS)
    for g, want in zip(got, diametral(px, py)):
        np.testing.assert_allclose(g, want, rtol=1e-9, atol=1e-9 * P / (R * T))
    sxx, syy, sxy = pe.disk_stress(0.0, 0.0, (0.0, 0.0), R, T, *LOADS)
    assert sxx == pytest.approx(2 * P / (math.pi * D * T)) and syy == pytest.approx(-6 * P / (math.pi * D * T))
    # Along the loaded diameter: sigma_1 - sigma_2 = 8 P D / (pi t (D^2 - 4 y^2)).
    y = np.linspace(-0.9 * R, 0.9 * R, 51)
    ds = pe.principal_difference(*pe.disk_stress(np.zeros_like(y), y, (0.0, 0.0), R, T, *LOADS))
    np.testing.assert_allclose(ds, 8 * P * D / (math.pi * T * (D ** 2 - 4 * y ** 2)), rtol=1e-9)


def test_the_disk_s_stress_does_not_depend_on_where_it_is():
    here = pe.disk_stress(0.001, 0.002, (0.0, 0.0), R, T, *LOADS)
    there = pe.disk_stress(0.101, -0.198, (0.1, -0.2), R, T, [(0.1, -0.2 + R), (0.1, -0.2 - R)], [P, P])
    np.testing.assert_allclose(there, here, rtol=1e-7)


def dark_fringes_on_the_diameter(force, fringe_value, pixels=801, reach=0.8):
    """Dark fringes (minima of the rendered intensity) on the loaded diameter, |y| < reach R."""
    img, mask, x, y = pe.disk_image(R, T, LOADS[0], [force, force], fringe_value, pixels)
    col = img[:, pixels // 2]
    yy = y[:, pixels // 2]
    keep = np.abs(yy) < reach * R
    v = col[keep]
    minima = (v[1:-1] < v[:-2]) & (v[1:-1] <= v[2:]) & (v[1:-1] < 0.05)
    return int(minima.sum())


def expected_fringes(force, fringe_value, reach=0.8):
    """Integer fringe orders N = 8 F D / (pi f (D^2 - 4 y^2)) between the centre and |y| = reach R,
    both halves, and the centre's if it is one."""
    n0 = 8 * force / (math.pi * D * fringe_value)
    top = n0 / (1 - reach ** 2)
    return 2 * (math.floor(top) - math.floor(n0))


def test_fringes_on_the_loaded_diameter_match_the_closed_form_and_grow_linearly_with_the_load():
    f_sigma = pe.fringe_value_for(P, D, fringes=1.0)  # one fringe order at the centre under P
    loads = np.array([1.3, 2.3, 3.3, 4.3]) * P
    counted = np.array([dark_fringes_on_the_diameter(f, f_sigma) for f in loads])
    expected = np.array([expected_fringes(f, f_sigma) for f in loads])
    np.testing.assert_array_equal(counted, expected)
    slope, intercept = np.polyfit(loads / P, counted, 1)
    assert np.max(np.abs(counted - (slope * loads / P + intercept))) <= 1.0  # linear in the load
    assert slope == pytest.approx(2 * (1 / (1 - 0.8 ** 2) - 1), rel=0.2)   # 2 (N_max - N_0) per P


def test_the_intensity_is_sin_squared_of_pi_times_the_fringe_order():
    ds = np.array([0.0, 0.25, 0.5, 1.0]) * 1e3 / T
    np.testing.assert_allclose(pe.intensity(ds, T, 1e3), [0.0, 0.5, 1.0, 0.0], atol=1e-12)
    assert pe.fringe_order(1e3 / T, T, 1e3) == pytest.approx(1.0)


def test_g_squared_grows_with_the_force():
    f_sigma = pe.fringe_value_for(P, D, fringes=1.0)
    forces = np.linspace(0.05, 2.0, 12) * P
    g2 = []
    for f in forces:
        img, mask, _, _ = pe.disk_image(R, T, LOADS[0], [f, f], f_sigma, pixels=128)
        g2.append(pe.gradient_squared(np.nan_to_num(img), mask))
    assert np.all(np.diff(g2) > 0)
    unloaded, mask, _, _ = pe.disk_image(R, T, [], [], f_sigma, pixels=32)
    assert np.nanmax(unloaded) == 0.0 and pe.gradient_squared(np.nan_to_num(unloaded), mask) == 0.0


def test_a_frame_s_picture_from_its_overlaps():
    # Two disks pressed together and a third alone: the pair lights up, the lone one stays dark.
    pos = np.array([[0.0, R], [0.0, 3 * R - 1e-4], [0.03, R]])
    radius = np.full(3, R)
    seg = np.array([[-0.05, 0.0, 0.05, 0.0]])
    c = pe.hertz_forces(pos, radius, seg, 4.8e6, 0.5)
    pair = (c["i"] == 0) & (c["j"] == 1)
    assert pair.sum() == 1
    e_star = 4.8e6 / (2 * 0.75)
    assert c["fn"][pair][0] == pytest.approx(4 / 3 * e_star * math.sqrt(R / 2) * 1e-4 ** 1.5)
    assert c["y"][pair][0] == pytest.approx(2 * R - 0.5e-4)
    assert set(c["j"][c["j"] < 0]) <= {-1}
    loads = pe.loads_per_disk(3, c["i"], c["j"], c["fn"], c["x"], c["y"])
    f_sigma = pe.fringe_value_for(c["fn"].max() if c["fn"].size else 1.0, D)
    img, _ = pe.render(pos, radius, loads, T, f_sigma, (-0.01, 0.04, 0.0, 0.02), 4000)
    assert img.shape == (80, 200)
    left = img[:, :40]
    lone = img[:, 144:176]
    assert np.nanmax(left) > 0.5 and np.nanmax(lone) == 0.0
    assert np.isnan(img[0, -1])  # no disk there


def test_a_frame_s_disk_forces_are_the_step_s_line_contact():
    from hopper_sim.contact.laws import line_contact_force

    pos = np.array([[0.0, R + 1e-3], [0.0, 3 * R + 1e-3 - 1e-4]])
    c = pe.hertz_forces(pos, np.full(2, R), np.zeros((0, 4)), 4.8e6, 0.5, shape="disk",
                        thickness=T)
    e_star = 4.8e6 / (2 * 0.75)
    alpha = 2 * R - (pos[1, 1] - pos[0, 1])
    assert c["fn"][0] == line_contact_force(alpha, e_star, T, 2 * R)[0]
