"""Static face friction on the plates (docs/model/plate-friction.md): a spring per particle,
capped at mu_p N, against its closed forms; its history through rebuilds and checkpoints."""

import math

import numpy as np
import pytest

from hopper_sim.contact.laws import plate_spring_force
from hopper_sim.engine.simulation import (PLATE_DAMPING_RATIO, ContactModel, Engine, Walls,
                                          sub_models)
from hopper_sim.scene import checkpoint, config
from hopper_sim.scene.build import build
from hopper_sim.scene.fill import place_in_rows

G = 9.81
R, L = 0.00301, 0.0032  # the thesis' small disk, m
LOAD = 0.5  # plate load, of the weight


def one_particle(mu_p, angle=0.0, shape="disk", vel=(0.0, 0.0)):
    """A particle on the plates, pushed along them by gravity (``angle`` degrees from -y):
    the constant in-plane force F = m g against a Coulomb limit mu_p N, N = LOAD m g."""
    c = ContactModel(model="elastic", plate_friction=mu_p, plate_load=LOAD)
    a = math.radians(angle)
    g = (G * math.sin(a), -G * math.cos(a))
    return Engine([[0.0, 0.0]], [R], c, gravity=g, vel=[vel], threads=1, shape=shape,
                  thickness=L if shape == "disk" else None)


def test_the_law_sticks_below_the_cap_and_slides_on_it():
    # below the cap: spring plus dashpot
    fx, fy, xx, xy = plate_spring_force(1e-6, -2e-6, 0.01, 0.02, 1e-5, 1e5, 2.0, 10.0)
    assert (xx, xy) == (1e-6 + 1e-7, -2e-6 + 2e-7)
    assert (fx, fy) == pytest.approx((-1e5 * xx - 0.02, -1e5 * xy - 0.04), rel=1e-15)
    # past it: the spring cut back along itself to |k xi| = cap, the force -cap xi / |xi|
    fx, fy, xx, xy = plate_spring_force(3e-4, 4e-4, 0.0, 0.0, 1e-5, 1e5, 2.0, 10.0)
    assert math.hypot(fx, fy) == pytest.approx(10.0, rel=1e-15)
    assert (xx, xy) == pytest.approx((6e-5, 8e-5), rel=1e-14)
    assert (fx, fy) == pytest.approx((-6.0, -8.0), rel=1e-14)
    # the dashpot never takes the force past the cap
    fx, fy, _, _ = plate_spring_force(0.0, 0.0, 100.0, 0.0, 0.0, 1e5, 2.0, 10.0)
    assert (fx, fy) == (-10.0, 0.0)


@pytest.mark.parametrize("shape", ["disk", "sphere"])
@pytest.mark.parametrize("ratio,angle", [(0.5, 0.0), (0.75, 30.0)])
def test_below_the_coulomb_limit_the_plates_hold_the_particle(shape, ratio, angle):
    """F = ratio mu_p N: the particle settles as the damped oscillator m x'' = F - k_p x - c_p x'
    does, at x = F / k_p along F, and comes to rest there (the old law let it creep at a speed
    of 20 (F / m) dt: some 5 mm/s). The oscillator's friction k_p x + c_p x' peaks at 1.30 F
    (damping ratio 0.5), so it stays below the cap up to F = 0.77 mu_p N."""
    eng = one_particle(1.0 / (ratio * LOAD), angle, shape)
    m = eng.mass[0]
    k = eng.plate_spring_stiffness(0, LOAD * m * G)
    w = math.sqrt(k / m)
    assert w * eng.dt < 0.2  # the spring's period is resolved by the step
    z = PLATE_DAMPING_RATIO
    wd = w * math.sqrt(1 - z * z)
    along = np.array([math.sin(math.radians(angle)), -math.cos(math.radians(angle))])
    x_static = m * G / k
    worst = 0.0
    for s in range(1, 401):
        eng.run(1)
        t = s * eng.dt
        x = x_static * (1 - math.exp(-z * w * t) * (math.cos(wd * t) + z / math.sqrt(1 - z * z)
                                                    * math.sin(wd * t)))
        worst = max(worst, float(np.abs(eng.pos[0] - x * along).max()))
    assert worst < 0.03 * x_static  # the closed form, within the step's error
    eng.run(4000)
    np.testing.assert_allclose(eng.pos[0], x_static * along, rtol=1e-9, atol=1e-12 * x_static)
    assert np.abs(eng.vel[0]).max() < 1e-12
    np.testing.assert_allclose(eng.plate_xi[0], eng.pos[0], rtol=0, atol=1e-18)


@pytest.mark.parametrize("shape", ["disk", "sphere"])
def test_just_below_the_limit_it_slips_in_the_overshoot_and_then_holds(shape):
    """F = 0.95 mu_p N: the spring's overshoot reaches the cap and the particle slips a little,
    then the plates hold it: at rest, its spring at F / k_p."""
    eng = one_particle(1.0 / (0.95 * LOAD), 0.0, shape)
    m = eng.mass[0]
    k = eng.plate_spring_stiffness(0, LOAD * m * G)
    eng.run(400)
    assert -eng.pos[0, 1] > 1.01 * m * G / k  # it slipped
    eng.run(4000)
    assert eng.plate_xi[0, 1] == pytest.approx(-m * G / k, rel=1e-9)
    assert -eng.pos[0, 1] < 4.0 * m * G / k  # by a few of the spring's travels (3.3 here)
    assert np.abs(eng.vel[0]).max() < 1e-12


@pytest.mark.parametrize("shape", ["disk", "sphere"])
@pytest.mark.parametrize("ratio,angle", [(1.1, 0.0), (2.0, -40.0)])
def test_above_the_coulomb_limit_the_particle_slides_at_the_laws_rate(shape, ratio, angle):
    """F = ratio mu_p N: once the spring reaches the cap (within mu_p N / k_p of travel) the
    particle slides with acceleration (F - mu_p N) / m exactly; its speed is the closed form's,
    a t, give or take what the elastic start can add: (mu_p N / m) t_s, t_s the time to travel
    mu_p N / k_p."""
    mu_p = 1.0 / (ratio * LOAD)
    eng = one_particle(mu_p, angle, shape)
    m = eng.mass[0]
    cap = mu_p * LOAD * m * G
    k = eng.plate_spring_stiffness(0, LOAD * m * G)
    a = G - cap / m
    along = np.array([math.sin(math.radians(angle)), -math.cos(math.radians(angle))])
    eng.run(1000)
    v1, t1 = eng.vel[0].copy(), eng.t
    eng.run(1000)
    v2, t2 = eng.vel[0].copy(), eng.t
    np.testing.assert_allclose((v2 - v1) / (t2 - t1), a * along, rtol=1e-9, atol=1e-9 * a)
    t_s = math.sqrt(2.0 * (cap / k) / a)
    speed = float(v2 @ along)
    assert a * t2 <= speed <= a * t2 + (cap / m) * t_s
    assert eng.plate_xi[0] @ along == pytest.approx(cap / k, rel=1e-12)  # held at the cap


def test_a_thrown_disk_stops_where_coulomb_says_and_stays():
    """Thrown up the plates' incline (F = m g down, mu_p N = 1.5 F): it slides with deceleration
    g + mu_p N / m, stops, and the plates then hold it against its weight for good."""
    v0 = 0.2
    eng = one_particle(1.5 / LOAD, shape="disk", vel=(0.0, v0))
    a_up = G * (1 + 1.5)
    eng.run(int(2.0 * v0 / a_up / eng.dt))  # stopped at t_top, and a few spring periods on
    elastic = G * eng.mass[0] / eng.plate_spring_stiffness(0, LOAD * eng.mass[0] * G)  # F / k_p
    top = v0 * v0 / (2 * a_up)
    # give or take the spring's travel, from +mu_p N / k_p sliding up to -F / k_p held, and
    # what its overshoot slips on the way (3.3 F / k_p in all here)
    assert abs(eng.pos[0, 1] - top) < 1e-3 * top + 4.0 * elastic
    y_stop = eng.pos[0, 1]
    eng.run(20000)  # half a second
    assert abs(eng.pos[0, 1] - y_stop) < 1e-3 * elastic
    assert np.abs(eng.vel[0]).max() < 1e-12


def bed(mu_p=0.5, load=0.2, wedge=0.1, threads=1):
    """Forty disks poured into a small box with plates: contacts, walls and face springs."""
    rng = np.random.default_rng(3)
    radii = rng.uniform(0.003, 0.0038, 40)
    pos, top = place_in_rows(radii, -0.025, 0.025, 0.0, 0.0005, rng)
    walls = Walls()
    walls.add("floor", (-0.025, 0.0), (0.025, 0.0), False, False)
    walls.add("left", (-0.025, 0.0), (-0.025, top + 0.05), False, False)
    walls.add("right", (0.025, 0.0), (0.025, top + 0.05), False, False)
    c = ContactModel(model="elastic", damping=0.5, plate_friction=mu_p, plate_load=load,
                     plate_wedge=wedge)
    return Engine(pos, radii, c, walls=walls, shape="disk", thickness=L, threads=threads,
                  chunks=4)


def state(eng):
    return {k: getattr(eng, k).copy() for k in ("pos", "vel", "omega", "force", "torque", "plate_xi")}


def assert_same(a, b):
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.fixture(scope="module")
def straight():
    """The bed run 3000 steps at once, on one thread and on two."""
    runs = []
    for threads in (1, 2):
        eng = bed(threads=threads)
        eng.run(3000)
        runs.append(state(eng))
    return runs


def test_runs_with_plates_are_deterministic_on_any_thread_count(straight):
    assert_same(straight[0], straight[1])
    assert np.abs(straight[0]["plate_xi"]).max() > 0.0


def test_the_face_springs_survive_a_list_rebuild(straight):
    eng = bed()
    eng.run(1500)
    rebuilds = eng.rebuilds
    eng.rebuild()
    eng.run(1500)
    assert eng.rebuilds > rebuilds
    assert_same(state(eng), straight[0])


def test_the_face_springs_survive_a_checkpoint_and_restore(straight):
    eng = bed()
    eng.run(1500)
    saved = checkpoint.engine_state(eng)
    assert np.abs(saved["plate_xi"]).max() > 0.0
    fresh = bed()
    checkpoint.restore_engine(fresh, saved)
    fresh.run(1500)
    assert_same(state(fresh), straight[0])
    # without the springs' history the continuation is another one
    forgetful = bed()
    checkpoint.restore_engine(forgetful, saved)
    forgetful.plate_xi[:] = 0.0
    forgetful.run(1500)
    assert not np.array_equal(forgetful.pos, straight[0]["pos"])


def test_a_particle_that_leaves_forgets_its_spring():
    eng = bed()
    eng.run(500)
    eng.remove([0, 7])
    assert np.all(eng.plate_xi[[0, 7]] == 0.0) and np.abs(eng.plate_xi).max() > 0.0


def test_scenes_without_a_plate_load_compile_no_plates_and_keep_no_spring():
    """plates.friction alone (no load, no wedge) or none: the kernel gets no plate sub-model
    (its no-plates version, the thesis', unchanged) and the springs stay zero."""
    for plates in ({}, {"friction": 0.4}):
        cfg = config.resolve({"particles": {"count": 30}, "plates": plates})
        eng = build(cfg).engine
        assert not sub_models("sphere", eng.contact)[2] and eng.units[2] is None
        eng.run(50)
        assert not eng.plate_xi.any()


@pytest.mark.parametrize("shape,model", [("disk", "elastic"), ("sphere", "plastic")])
def test_the_face_spring_is_resolved_by_the_scene_step(shape, model):
    """omega_p dt of the thesis' particles at the automatic step, at a face load of a hundred
    weights (a wedge in a deep arch): far below the explicit step's limit of 2. k_p grows as
    N^(1/3), so omega_p dt as N^(1/6)."""
    cfg = config.resolve({"particles": {"count": 30, "shape": shape}, "material": {"model": model},
                          "plates": {"friction": 0.5, "load": 0.2}})
    eng = build(cfg).engine
    m = eng.mass
    w_dt = max(math.sqrt(eng.plate_spring_stiffness(i, 100.0 * m[i] * G) / m[i]) * eng.dt
               for i in range(eng.n))
    assert w_dt < 0.35
