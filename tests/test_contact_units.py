"""The contact sub-models as units: the registry and everything checked against it, and each
new law against its closed form (constant restitution, disks, rolling resistance, face friction)."""

import math
from decimal import Decimal, getcontext
from importlib import resources

import numpy as np
import pytest
import yaml
from scipy.special import lambertw

from hopper_sim import materials as mat
from hopper_sim.cli import build_parser
from hopper_sim.collide import calibrated, collide
from hopper_sim.contact.laws import (line_contact_compression, line_contact_force,
                                     line_contact_solve, line_table_error_bound)
from hopper_sim.contact.units import (NORMAL_LAWS, ROLLING_LAWS, TANGENTIAL_LAWS, ContactModel,
                                      head_on, reference_pair)
from hopper_sim.engine.contacts import (ARM_I, ARM_J, FN, FT, NX, NY, ROLL, contact_forces,
                                         contact_rows)
from hopper_sim.engine.simulation import Engine, ParameterError, Walls
from hopper_sim.scene import config
from hopper_sim.scene.build import build
from hopper_sim.scene.fill import settle

D, L = 0.00602, 0.0032
REPO = resources.files("hopper_sim").joinpath("..", "..")


def frictionless(**kw):
    return ContactModel(friction=0.0, wall_friction=0.0, **kw)


# The registry is the one list ------------------------------------------------------------

def test_schema_cli_and_workflow_list_the_registered_units():
    scene = yaml.safe_load(resources.files("hopper_sim").joinpath("scene/scene.schema.yaml").read_text())
    props = scene["properties"]
    assert props["material"]["properties"]["model"]["enum"] == list(NORMAL_LAWS)
    assert props["material"]["properties"]["tangential"]["enum"] == list(TANGENTIAL_LAWS)
    assert props["rolling"]["properties"]["model"]["enum"] == list(ROLLING_LAWS)
    for law in NORMAL_LAWS.values():  # each calibrated coefficient is a material key, null = fit it
        assert props["material"]["properties"][law.calibrated]["default"] is None
    workflow = yaml.safe_load((REPO / "workflow/schemas/config.schema.yaml").read_text())
    enums = []

    def walk(node):
        if isinstance(node, dict):
            if "enum" in node and "plastic" in node["enum"]:
                enums.append(node["enum"])
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)
    walk(workflow)
    assert enums and all(e == list(NORMAL_LAWS) for e in enums)
    collide_parser = build_parser()._subparsers._group_actions[0].choices["collide"]
    choices = {a.dest: a.choices for a in collide_parser._actions if a.choices}
    assert list(choices["model"]) == list(NORMAL_LAWS)
    assert list(choices["rolling"]) == list(ROLLING_LAWS)


def test_history_width_is_the_sum_of_the_units():
    assert ContactModel(model="elastic").history_width == 0
    assert ContactModel(model="plastic").history_width == 3
    c = ContactModel(model="plastic", rolling="epsd2", rolling_friction=0.1)
    assert c.history_width == 4 and c.rolling_column == 3
    assert ContactModel(model="restitution", rolling="epsd2").rolling_column == 0
    assert ContactModel().rolling_column == -1


@pytest.mark.parametrize("field,value", [("damping_ratio", -0.1), ("rolling_friction", -1.0),
                                         ("plate_friction", -0.2), ("plate_load", 1.5),
                                         ("plate_wedge", -0.1), ("plate_wedge", 1.5),
                                         ("rolling", "sds"), ("model", "hooke")])
def test_bad_unit_parameters_name_the_field(field, value):
    with pytest.raises(ParameterError, match=field):
        Engine([[0, 0]], [0.003], ContactModel(**{field: value}))


def test_the_plastic_law_is_refused_for_disks_with_the_allowed_laws():
    with pytest.raises(ParameterError, match="'elastic', 'restitution'"):
        Engine([[0, 0]], [0.003], ContactModel(model="plastic"), shape="disk", thickness=L)
    with pytest.raises(ParameterError, match="material.model = 'plastic'"):
        config.resolve({"particles": {"shape": "disk"}})


def _rebuilt_forces(eng):
    """Per-particle force and torque summed from the force-chain rows (``contact_rows``) in the
    step's own order and arithmetic (``kernel._chunk_forces``: each chunk's buffer, then the
    buffers in order), so that equal per-contact forces give equal bits."""
    i_all, j_all, rows = contact_rows(eng)
    mu_pp, mu_pw = eng.contact.friction, eng.contact.wall_friction
    rolling = eng.units[1] is not None
    chunk_of = np.zeros(eng.n, np.int64)
    n_alive = eng.alive.size
    for c in range(eng.chunks):
        chunk_of[eng.alive[c * n_alive // eng.chunks:(c + 1) * n_alive // eng.chunks]] = c
    buf = np.zeros((eng.chunks, eng.n, 3))
    by_particle = {}
    for m, i in enumerate(i_all):
        by_particle.setdefault(int(i), []).append(m)
    for i in eng.alive:
        b = buf[chunk_of[i]]
        fxi = fyi = ti = 0.0
        for m in by_particle.get(int(i), []):
            j = int(j_all[m])
            fn, ft, nx, ny = rows[m, FN], rows[m, FT], rows[m, NX], rows[m, NY]
            li, lj, m_r = rows[m, ARM_I], rows[m, ARM_J], rows[m, ROLL]
            if j >= 0:
                fx, fy = -fn * nx, -fn * ny
                if mu_pp > 0.0:
                    fx -= ft * ny
                    fy += ft * nx
                    ti += li * ft
                    b[j, 2] += lj * ft
                if rolling:
                    ti += m_r
                    b[j, 2] -= m_r
                fxi += fx
                fyi += fy
                b[j, 0] -= fx
                b[j, 1] -= fy
            else:
                fxi -= fn * nx
                fyi -= fn * ny
                if mu_pw > 0.0:
                    fxi -= ft * ny
                    fyi += ft * nx
                    ti += li * ft
                if rolling:
                    ti += m_r
        b[i, 0] += fxi
        b[i, 1] += fyi
        b[i, 2] += ti
    total = np.zeros((eng.n, 3))
    for c in range(eng.chunks):
        total += buf[c]
    return total


@pytest.mark.parametrize("sets", [[], ["material.model=restitution"], ["material.model=plastic"],
                                  ["material.model=elastic", "particles.shape=disk"],
                                  ["material.model=restitution", "particles.shape=disk"],
                                  ["rolling.model=epsd2", "rolling.friction=0.2"]])
def test_force_chains_equal_the_kernels_forces_to_the_bit(sets):
    # The pictures' per-contact forces are the step's (``engine.pair``): summed as the step sums
    # them, on a settled bed and then flowing, they give its forces and torques bit for bit.
    cfg = config.resolve({"container": {"width": 0.10, "height": 0.20},
                          "hopper": {"angle": 60.0, "opening": 0.04}, "particles": {"count": 150}},
                         sets + ["threads=1"])
    scene = build(cfg)
    eng = scene.engine
    settle(eng, 0.5, 1e-7)
    for flowing in (False, True):
        if flowing:
            eng.walls.active[scene.wall_ids["plate"]] = False
            eng.invalidate()
            eng.run(int(0.1 / eng.dt))  # flowing: the gate opened 0.1 s ago
            assert np.abs(eng.vel).max() > 0.05
            assert eng._sorted_at > 0  # renumbered by place: the pictures still equal the step
        # (pictures first: a pass that caps a sliding spring writes it back, and the spring
        # read back gives the cap again only to within an ulp)
        rebuilt = _rebuilt_forces(eng)[eng.alive]
        eng.compute_forces()
        assert np.array_equal(rebuilt[:, :2], eng.force[eng.alive])
        assert np.array_equal(rebuilt[:, 2], eng.torque[eng.alive])
    assert np.array_equal(contact_forces(eng)["fn"], contact_rows(eng)[2][:, FN])


# Constant restitution ---------------------------------------------------------------------

@pytest.mark.parametrize("wall", [False, True])
def test_restitution_law_keeps_its_target_at_every_speed(wall):
    c = calibrated(frictionless(model="restitution"), 0.7, 0.5)
    for v in (0.05, 0.2, 0.5, 1.0, 2.0):
        e = collide(c, D, speed=v, wall=wall, steps_per_contact=200).restitution
        assert e == pytest.approx(0.7, rel=0.005)
    # The law's ODE has no speed scale: the same gamma at every speed, pair or wall, exactly.
    m, r, rs, es = reference_pair(c, D, None, wall, "sphere", None)
    for v in (0.05, 2.0):
        assert head_on("restitution", "sphere", c, v, m, r, rs, es)[0] == pytest.approx(0.7, abs=1e-7)


def test_restitution_gamma_beats_the_linear_spring_formula():
    # LIGGGHTS/LAMMPS take gamma from the linear spring's ln e / sqrt(ln^2 e + pi^2): on Hertz
    # it gives a restitution above the target. Ours is fitted on the Hertz ODE itself.
    c = calibrated(frictionless(model="restitution"), 0.7, 0.5)
    beta = abs(math.log(0.7)) / math.sqrt(math.log(0.7) ** 2 + math.pi**2)
    gamma_linear = 2.0 * math.sqrt(5.0 / 6.0) * beta
    assert c.damping_ratio > gamma_linear
    m, r, rs, es = reference_pair(c, D, None, False, "sphere", None)
    e_linear = head_on("restitution", "sphere", ContactModel(model="restitution", damping_ratio=gamma_linear),
                       0.5, m, r, rs, es)[0]
    assert e_linear > 0.71


# Disks: Hertz line contact ----------------------------------------------------------------

def test_line_contact_inversion_matches_lambert_w():
    for r_sum in (0.003, 0.006):
        for alpha in np.geomspace(1e-9, 0.5, 25) * r_sum:
            s = alpha / (4 * r_sum)
            # alpha/(4 r_sum) = u (-ln u - 1), u = q / (4 r_sum): u = exp(W_-1(-e s) - 1)
            u = math.exp(lambertw(-math.e * s, -1).real - 1.0)
            assert line_contact_compression(alpha, r_sum) == pytest.approx(4 * r_sum * u, rel=1e-11)
            q = line_contact_compression(alpha, r_sum)
            assert mat.line_contact_approach(q, r_sum) == pytest.approx(alpha, rel=1e-11)
    # the round trip through the closed-form approach, densely, to round-off: the solve stops
    # on its error estimate, not on a fixed count, and must not stop early anywhere
    for r_sum in (0.003, 0.006):
        for alpha in np.geomspace(1e-9, 0.54, 400) * r_sum:
            q = line_contact_compression(alpha, r_sum)
            assert mat.line_contact_approach(q, r_sum) == pytest.approx(alpha, rel=2e-14)


def _line_compression_40_digits(alpha, r_sum):
    """q / (4 r_sum) = e^-t of the line contact, t - ln(t - 1) = ln(4 r_sum / alpha) solved by
    Newton's method in 40-digit decimal arithmetic."""
    getcontext().prec = 40
    big_l = -(Decimal(alpha) / (4 * Decimal(r_sum))).ln()
    t = big_l + big_l.ln()
    for _ in range(80):
        t -= (t - (t - 1).ln() - big_l) / (1 - 1 / (t - 1))
    return (-t).exp(), t


def _in_line_table(alpha, r_sum):
    """Whether ``line_contact_force`` reads its table at alpha: s = alpha / (4 r_sum) in
    [2^-64, 2^-4)."""
    return 2.0**-64 <= alpha / (4 * r_sum) < 2.0**-4


def test_line_contact_force_and_stiffness_over_every_overlap():
    # from first touch through the table to the fold: within the table's proven bound of the
    # 40-digit solve inside it, to round-off outside it
    e_star, thickness = 3.2e6, 0.0032
    scale = math.pi * e_star * thickness
    bound_f, bound_k = line_table_error_bound()
    for r_sum in (0.003, 0.0077):
        edges = 4.0 * 2.0 ** -np.array([4.0, 64.0])  # the table's ends, alpha / r_sum
        for alpha in np.concatenate([np.geomspace(1e-40, 0.54, 900), edges,
                                     np.nextafter(edges, 0)]) * r_sum:
            u, t = _line_compression_40_digits(alpha, r_sum)
            f, k = line_contact_force(alpha, e_star, thickness, r_sum)
            table = _in_line_table(alpha, r_sum)
            # k = scale / (t - 2) amplifies t's round-off by t / (t - 2) towards the fold
            round_off = 2e-15 * float(t / (t - 2))
            assert f == pytest.approx(scale * 4 * r_sum * float(u),
                                      rel=bound_f + 1e-14 if table else 2e-15, abs=0)
            assert k == pytest.approx(scale / float(t - 2),
                                      rel=bound_k + 1e-14 if table else round_off, abs=0)
    assert line_contact_force(0.0, e_star, thickness, 0.006) == (0.0, 0.0)


def test_line_contact_table_error_bound_holds_densely():
    # The cubics' proven bound (h^4 / 384 max|f''''|, laws.line_table_error_bound) is within
    # the 1e-11 class, and the error against the round-off solve stays inside it everywhere:
    # densely over the table, and on both sides of every seam between binades.
    bound_f, bound_k = line_table_error_bound()
    assert bound_f < 5e-12 and bound_k < 5e-12
    e_star, thickness, r_sum = 3.2e6, 0.0032, 0.006
    scale = math.pi * e_star * thickness
    seams = 2.0 ** -np.arange(4.0, 65.0)
    s_all = np.concatenate([np.geomspace(2.0**-64, 2.0**-4, 200001), seams,
                            np.nextafter(seams, 0), np.nextafter(seams, 1)])
    err_f = err_k = 0.0
    for s in s_all:
        alpha = 4 * r_sum * s
        if not _in_line_table(alpha, r_sum):
            continue
        f, k = line_contact_force(alpha, e_star, thickness, r_sum)
        t, q = line_contact_solve(alpha, r_sum)
        err_f = max(err_f, abs(f / (scale * q) - 1))
        err_k = max(err_k, abs(k * (t - 2) / scale - 1))
    assert err_f <= bound_f + 1e-14 and err_k <= bound_k + 1e-14


@pytest.mark.parametrize("wall", [False, True])
@pytest.mark.parametrize("speed", [0.05, 0.5, 2.0])
def test_disk_contact_time_overlap_force_against_the_line_contact_closed_form(speed, wall):
    c = frictionless(model="elastic")
    m, _, r_sum, e_star = reference_pair(c, D, None, wall, "disk", L)
    closed = (mat.line_contact_time(m, r_sum, e_star, L, speed),
              mat.line_max_overlap(m, r_sum, e_star, L, speed),
              mat.line_max_force(m, r_sum, e_star, L, speed))
    fine = collide(c, D, speed=speed, wall=wall, shape="disk", thickness=L, steps_per_contact=100)
    assert fine.contact_time == pytest.approx(closed[0], rel=2e-3)
    assert fine.max_overlap == pytest.approx(closed[1], rel=1e-3)
    assert fine.max_force == pytest.approx(closed[2], rel=1e-3)
    assert fine.restitution == pytest.approx(1.0, abs=2e-3)
    # The ODE of the same law agrees with the quadrature to its own accuracy.
    e, t_c, a_max = head_on("elastic", "disk", c, speed, m, 0.0, r_sum, e_star, L)
    assert t_c == pytest.approx(closed[0], rel=1e-7) and a_max == pytest.approx(closed[1], rel=1e-6)


def test_disk_dt_rule_uses_the_line_contact_time():
    c = frictionless(model="elastic", youngs=4.8e8)  # stiff: the contact time limits dt
    eng = Engine([[0, 0]], [D / 2], c, shape="disk", thickness=L, gravity=(0, 0))
    m = float(eng.mass[0])
    assert eng.dt_report.hertz_time == pytest.approx(
        mat.line_contact_time(m / 2, D, c.e_star_pp, L, 1.0), rel=1e-9)
    sphere = Engine([[0, 0]], [D / 2], c, gravity=(0, 0))
    assert eng.dt_report.hertz_time != pytest.approx(sphere.dt_report.hertz_time, rel=0.05)


def test_disk_restitution_law_is_nearly_constant_and_calibrated():
    c = calibrated(frictionless(model="restitution"), 0.7, 0.5, shape="disk", thickness=L)
    m, _, r_sum, e_star = reference_pair(c, D, None, False, "disk", L)
    es = [head_on("restitution", "disk", c, v, m, 0.0, r_sum, e_star, L)[0] for v in (0.05, 0.5, 2.0)]
    assert es[1] == pytest.approx(0.7, abs=1e-8)
    assert max(es) - min(es) < 0.005  # the logarithm leaves a weak speed dependence
    # and the engine converges to it (first order: the damping force starts with a jump)
    assert collide(c, D, speed=0.5, shape="disk", thickness=L, steps_per_contact=200).restitution \
        == pytest.approx(0.7, rel=0.002)


# Rolling resistance -----------------------------------------------------------------------

def _sphere_on_incline(tilt_deg, mu_roll, t_end=0.3):
    """A sphere resting on a flat wall, gravity tilted by ``tilt_deg``: (early, late) speeds."""
    g = 9.81
    c = ContactModel(model="elastic", damping=500.0, friction=1.0, wall_friction=1.0,
                     rolling="epsd2" if mu_roll > 0 else "none", rolling_friction=mu_roll)
    walls = Walls()
    walls.add("incline", (-1.0, 0.0), (1.0, 0.0), corner0=False, corner1=False)
    r = D / 2
    probe = Engine([[0.0, r]], [r], c, walls=walls, gravity=(0.0, -g), threads=1)
    probe.run(int(0.05 / probe.dt))  # let the normal contact settle
    th = math.radians(tilt_deg)
    eng = Engine(probe.pos, [r], c, walls=walls, gravity=(g * math.sin(th), -g * math.cos(th)),
                 threads=1)
    eng.run(int(0.1 / eng.dt))
    v1, t1 = float(eng.vel[0, 0]), eng.t
    eng.run(int((t_end - 0.1) / eng.dt))
    return v1, float(eng.vel[0, 0]), eng.t - t1


@pytest.mark.parametrize("mu_roll", [0.05, 0.2])
def test_a_sphere_rolls_down_an_incline_only_above_the_rolling_angle(mu_roll):
    critical = math.degrees(math.atan(mu_roll))
    v1, v2, _ = _sphere_on_incline(0.7 * critical, mu_roll)
    assert abs(v2) < 1e-3  # held by the rolling torque
    v1, v2, dt = _sphere_on_incline(1.5 * critical, mu_roll)
    th = math.radians(1.5 * critical)
    expected = 9.81 * (math.sin(th) - mu_roll * math.cos(th)) / 1.4  # I = 2/5 m r^2
    assert (v2 - v1) / dt == pytest.approx(expected, rel=0.03)


def test_without_rolling_resistance_a_sphere_rolls_at_any_tilt():
    v1, v2, dt = _sphere_on_incline(2.0, 0.0)
    assert (v2 - v1) / dt == pytest.approx(9.81 * math.sin(math.radians(2.0)) / 1.4, rel=0.03)


def test_rolling_torques_conserve_angular_momentum():
    c = ContactModel(model="elastic", damping=200.0, friction=0.5, rolling="epsd2", rolling_friction=0.3)
    eng = Engine([[0.0, 0.0], [D * 0.999, 0.0]], [D / 2, D / 2], c, vel=[[0.0, 0.05], [0.0, -0.05]],
                 omega=[40.0, -10.0], gravity=(0, 0), threads=1)
    l0 = eng.angular_momentum()
    eng.run(400)
    assert eng.angular_momentum() == pytest.approx(l0, rel=1e-10, abs=1e-16)


# Face friction on the plates ------------------------------------------------------------

@pytest.mark.parametrize("mu,load", [(0.3, 0.5), (0.8, 0.25)])
def test_face_friction_slows_a_thrown_particle_as_coulomb_friction(mu, load):
    g, v0 = 9.81, 1.0
    c = ContactModel(model="elastic", plate_friction=mu, plate_load=load)
    eng = Engine([[0.0, 0.0]], [D / 2], c, vel=[[0.0, v0]], gravity=(0.0, -g), threads=1)
    a_up = g * (1 + mu * load)
    t_top = v0 / a_up
    ys, vs = [], []
    for _ in range(int(1.5 * t_top / eng.dt)):
        eng.run(1)
        ys.append(eng.pos[0, 1])
        vs.append(eng.vel[0, 1])
    assert max(ys) == pytest.approx(v0**2 / (2 * a_up), rel=2e-3)
    # falling, the friction acts upward: a = g (1 - mu N / mg)
    k0, k1 = int(1.2 * t_top / eng.dt), int(1.5 * t_top / eng.dt) - 1
    assert (vs[k1] - vs[k0]) / ((k1 - k0) * eng.dt) == pytest.approx(-g * (1 - mu * load), rel=2e-3)


@pytest.mark.parametrize("load", [0.0, 0.2])
def test_wedged_face_friction_takes_a_share_of_each_normal_contact_force(load):
    """Two spheres stacked on a floor, frictionless, all sliding along x (their face springs at
    the cap): the x force on each is the plates' friction alone, mu_p (load m g + wedge sum |F_n|),
    with the Hertz forces of its own contacts: the upper one's pair, the lower one's pair and
    floor (the pair's force reaches the second particle through the half list)."""
    g, mu_p, wedge, r = 9.81, 0.6, 0.05, D / 2
    a_pair, a_floor = 4e-5, 9e-5
    c = ContactModel(model="elastic", friction=0.0, wall_friction=0.0, plate_friction=mu_p,
                     plate_load=load, plate_wedge=wedge)
    walls = Walls()
    walls.add("floor", (-0.05, 0.0), (0.05, 0.0), False, False)
    y_low = r - a_floor
    pos = [[0.0, y_low], [0.0, y_low + 2 * r - a_pair]]
    eng = Engine(pos, [r, r], c, walls=walls, vel=[[0.7, 0.0], [0.7, 0.0]], gravity=(0.0, -g),
                 threads=1)
    eng.plate_xi[:] = (1e-3, 0.0)  # both have slid a millimetre: their springs at the cap
    eng.compute_forces()
    f_pair = mat.hertz_stiffness(c.e_star_pp, r / 2) * a_pair ** 1.5
    f_floor = mat.hertz_stiffness(c.e_star_pw, r) * a_floor ** 1.5
    m = eng.mass[0]

    def plates(contacts):  # Coulomb: the spring held at the cap, against the sliding
        return -mu_p * (load * m * g + wedge * contacts)

    assert eng.force[1, 0] == pytest.approx(plates(f_pair), rel=1e-9)
    assert eng.force[0, 0] == pytest.approx(plates(f_pair + f_floor), rel=1e-9)
    assert eng.force[1, 1] == pytest.approx(f_pair, rel=1e-12)  # the contact itself unchanged
    eng.vel[:] = 0.0  # at rest with the springs relaxed: zero, and finite without a weight share
    eng.plate_xi[:] = 0.0
    eng.invalidate()
    eng.compute_forces()
    assert np.all(np.isfinite(eng.force)) and np.all(eng.force[:, 0] == 0.0)


def test_wedged_face_friction_stops_a_sliding_bed_layer_at_its_rate():
    """A sphere sliding on a frictionless floor: its only contact carries its weight, so the
    plates decelerate it at mu_p (load + wedge) g until it stops."""
    g, mu_p, load, wedge, v0 = 9.81, 0.5, 0.1, 0.3, 0.2
    c = ContactModel(model="elastic", friction=0.0, wall_friction=0.0, plate_friction=mu_p,
                     plate_load=load, plate_wedge=wedge)
    c = calibrated(c, 0.7, 0.5)
    walls = Walls()
    walls.add("floor", (-1.0, 0.0), (1.0, 0.0), False, False)
    r = D / 2
    eng = Engine([[0.0, r]], [r], c, walls=walls, gravity=(0.0, -g), threads=1)
    settle(eng, 0.2, ke_per_particle=1e-14, check_every=0.01)
    eng.set_drag(0.0)
    eng.vel[0] = (v0, 0.0)
    eng.invalidate()
    steps = int(round(0.5 * v0 / (mu_p * (load + wedge) * g) / eng.dt))  # half way to rest
    eng.run(steps)
    assert eng.vel[0, 0] == pytest.approx(v0 - mu_p * (load + wedge) * g * steps * eng.dt, rel=0.01)


def test_face_friction_is_off_by_default_and_in_the_thesis_scene():
    assert ContactModel().plate_friction == 0.0
    cfg = config.resolve({})
    assert cfg["plates"]["friction"] == 0.0 and cfg["rolling"]["model"] == "none"


@pytest.mark.parametrize("law", list(NORMAL_LAWS))
def test_each_laws_default_time_step_meets_the_one_percent_criterion(law):
    """The default safety a unit declares per shape keeps the restitution within 1 % of a
    finely resolved collision at 0.1-2 m/s, pair and wall."""
    for shape in NORMAL_LAWS[law].shapes:
        c = calibrated(frictionless(model=law), 0.7, 0.5, shape=shape, thickness=L)
        for wall in (False, True):
            for v in (0.1, 2.0):
                at_default = collide(c, D, speed=v, wall=wall, shape=shape, thickness=L)
                fine = collide(c, D, speed=v, wall=wall, shape=shape, thickness=L, steps_per_contact=800)
                assert at_default.restitution == pytest.approx(fine.restitution, rel=0.01), (shape, wall, v)


def test_config_docs_and_scene_schema_list_every_unit_parameter():
    from hopper_sim.contact.units import all_parameters

    docs = (REPO / "config/README.md").read_text()
    cfg = config.resolve({})
    for p in all_parameters():
        section, key = p.scene_key.split(".")
        assert key in cfg[section], p.scene_key
        assert f"| `{p.scene_key}` | {p.unit} |" in docs, p.scene_key
    for table, key in ((NORMAL_LAWS, "material.model"), (TANGENTIAL_LAWS, "material.tangential"),
                       (ROLLING_LAWS, "rolling.model")):
        for name in table:
            assert f"`{key}: {name}`" in docs
