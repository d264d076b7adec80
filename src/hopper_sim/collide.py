"""Single-contact laboratory: two particles (or a particle and a flat wall) meet once.

The collision runs on the real engine, so what it measures is what a scene gets. Peaks of
overlap and force are refined by a parabola through the three samples around the maximum, and
the end of contact by linear interpolation of the overlap, so the figures are second-order in dt.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import asdict, dataclass

import numpy as np
from . import materials as mat
from .contact import units
from .contact.units import (  # noqa: F401 (the calibrations, re-exported for the CLI and tests)
    calibrated,
    damping_for_restitution,
    damping_ratio_for_restitution,
    yield_force_for_restitution,
)
from .errors import ParameterError
from .thesis import SMALL_DIAMETER_M
from .engine.simulation import (ContactModel, Engine, SimulationError, Walls, check_range,
                                particle_mass_inertia)

OVERLAP_LIMIT = 0.9  # the engine's default overlap.limit: deeper, a particle passes through


@dataclass
class Collision:
    restitution: float
    contact_time: float
    max_overlap: float
    max_force: float
    dt: float
    steps: int
    tangential_restitution: float | None
    angular_velocity: float | None
    angular_velocity2: float | None
    damping: float
    yield_force: float
    damping_ratio: float

    def as_dict(self):
        return asdict(self)


# The arguments an impact's closed forms depend on, with the thesis' values: the one to blame
# when a quantity cannot be represented is the first whose thesis value cures it.
IMPACT_DEFAULTS = {"youngs": 4.8e6, "density": 1035.0, "speed": 0.5, "diameter": SMALL_DIAMETER_M,
                   "diameter2": None, "thickness": 0.0032, "wall_youngs": math.inf}


def _impact_problem(contact, diameter, diameter2, speed, wall, shape, thickness, calibrate):
    """What in the closed forms of this impact is not a finite positive float of full
    precision (masses, modulus, contact time, deepest overlap, a plastic calibration's yield
    force), as a phrase, or None."""
    try:
        with np.errstate(all="raise"):
            m_star, r_star, _, e_star = units.reference_pair(contact, diameter, diameter2, wall,
                                                              shape, thickness)
            found = [("the reduced mass", m_star, "kg"), ("the contact modulus E*", e_star, "Pa"),
                     ("the contact time", elastic_contact_time(contact, speed, diameter, diameter2,
                                                               wall, shape, thickness), "s"),
                     ("the deepest overlap", elastic_max_overlap(contact, speed, diameter, diameter2,
                                                                 wall, shape, thickness), "m")]
            if calibrate is not None and contact.model == "plastic":
                target, at_speed = calibrate
                found.append(("the yield force the restitution target calls for",
                              units.yield_force_for_restitution.__wrapped__(
                                  contact, target, at_speed, diameter=diameter, diameter2=diameter2,
                                  wall=wall, shape=shape, thickness=thickness), "N"))
    except ParameterError:
        raise  # a range the closed forms themselves name (the line contact's)
    except (ArithmeticError, FloatingPointError, ValueError):
        return "computing the impact's contact time and overlap over- or underflows a float"
    for what, value, unit in found:
        if not (math.isfinite(value) and value >= sys.float_info.min):
            return f"{what} is {value:.3g} {unit}, not a finite positive number of full precision"
    return None


def check_impact(contact, diameter=SMALL_DIAMETER_M, diameter2=None, speed=0.5, wall=False,
                 shape="sphere", thickness=None, calibrate=None):
    """Refuse an impact whose closed forms cannot be represented (``_impact_problem``), naming
    the argument whose thesis value cures it; ``calibrate`` = (target, at_speed) checks a
    plastic calibration too. Called before anything runs or is calibrated."""
    problem = _impact_problem(contact, diameter, diameter2, speed, wall, shape, thickness, calibrate)
    if problem is None:
        return
    given = {"youngs": contact.youngs, "density": contact.density, "speed": speed,
             "diameter": diameter, "diameter2": diameter2, "thickness": thickness,
             "wall_youngs": contact.wall_youngs}
    for name, value in given.items():
        default = IMPACT_DEFAULTS[name]
        if value == default or value is None:
            continue
        trial = dict(given, **{name: default})
        c = dataclasses.replace(contact, youngs=trial["youngs"], density=trial["density"],
                                wall_youngs=trial["wall_youngs"])
        try:
            cured = _impact_problem(c, trial["diameter"], trial["diameter2"], trial["speed"], wall,
                                    shape, trial["thickness"], calibrate) is None
        except ParameterError:
            cured = False
        if cured:
            raise ParameterError(f"{name} = {value!r}: {problem}; allowed: a value that gives "
                                 f"representable quantities, as {default!r} does")
    raise ParameterError(f"the impact: {problem}; allowed: a material, size and speed whose "
                         f"masses, contact time and overlap are finite positive numbers")


def _peak(t, y):
    """Maximum of samples y(t), refined by the parabola through the top three."""
    k = int(np.argmax(y))
    if 0 < k < len(y) - 1:
        y0, y1, y2 = y[k - 1], y[k], y[k + 1]
        den = y0 - 2 * y1 + y2
        if den < 0:
            return y1 - 0.125 * (y2 - y0) ** 2 / den
    return y[k]


def collide(contact: ContactModel, diameter=SMALL_DIAMETER_M, diameter2=None, speed=1.0, angle=0.0,
            wall=False, dt=None, shape="sphere", thickness=None, steps_per_contact=None,
            integrator="verlet", safety=None):
    """Run one impact at relative speed ``speed`` (m/s), ``angle`` degrees from the normal.

    An impact the material cannot stop within the particles (the undamped contact's deepest
    overlap past OVERLAP_LIMIT of the smaller radius) is refused before it runs; one that ends
    with no sample in contact, or with the particles on each other's far side, is a
    SimulationError: neither is a collision whose restitution means anything."""
    check_range("speed", speed, 0.0, None)
    check_range("angle", angle, 0.0, 90.0, lo_open=False, hi_open=True)
    check_range("diameter", diameter, 0.0, None)
    diameter2 = diameter if diameter2 is None else check_range("diameter2", diameter2, 0.0, None)
    contact.validate()
    r1, r2 = diameter / 2, diameter2 / 2
    vn, vt = speed * math.cos(math.radians(angle)), speed * math.sin(math.radians(angle))
    check_impact(contact, diameter, diameter2, vn, wall, shape, thickness)
    deepest = elastic_max_overlap(contact, vn, diameter, diameter2, wall, shape, thickness)
    smaller = min(r1, r2) if not wall else r1
    if not deepest <= OVERLAP_LIMIT * smaller:
        raise ParameterError(
            f"speed = {speed!r} m/s: the particles would pass through each other, the contact "
            f"stopping them only at an overlap of {deepest / smaller:.3g} of the smaller radius "
            f"(undamped, youngs = {contact.youngs:g} Pa); allowed: an impact the material stops "
            f"within {OVERLAP_LIMIT} of the radius, a slower speed or a larger youngs")
    if wall:
        walls = Walls()
        span = 1000 * r1 + 10 * vt * 1.0
        walls.add("plate", (-span, 0.0), (span, 0.0), corner0=False, corner1=False)
        pos, radii, vel = [[0.0, r1]], [r1], [[vt, -vn]]
    else:
        walls = None
        pos, radii = [[0.0, 0.0], [r1 + r2, 0.0]], [r1, r2]
        # Centre-of-mass frame; particle 1 moves +x (toward 2) and +y (tangential).
        m1, _ = particle_mass_inertia(r1, contact.density, shape, thickness)
        m2, _ = particle_mass_inertia(r2, contact.density, shape, thickness)
        f1, f2 = m2 / (m1 + m2), m1 / (m1 + m2)
        vel = [[f1 * vn, f1 * vt], [-f2 * vn, -f2 * vt]]
    if dt is None and steps_per_contact is not None:
        dt = elastic_contact_time(contact, vn, diameter, diameter2, wall, shape, thickness) \
            / steps_per_contact
    policy = {} if safety is None else {"safety": safety}
    eng = Engine(pos, radii, contact, walls=walls, vel=vel, shape=shape, thickness=thickness,
                 gravity=(0.0, 0.0), dt=dt, impact_speed=max(vn, 1e-6), threads=1, integrator=integrator,
                 speed_limit=10 * speed + 1.0, skin=0.5 * min(r1, r2), **policy)

    def normal_state():
        if wall:
            return r1 - eng.pos[0, 1], -eng.vel[0, 1]
        d = eng.pos[1] - eng.pos[0]
        dist = math.hypot(*d)
        n = d / dist
        return r1 + r2 - dist, float((eng.vel[0] - eng.vel[1]) @ n)

    def tangential_slip():
        """Relative tangential velocity of the contact points, along z x n (n from 1 to 2)."""
        if wall:
            n = np.array([0.0, -1.0])
            dv = eng.vel[0]
            rot = eng.omega[0] * r1  # called out of contact only, where the arm is r
        else:
            d = eng.pos[1] - eng.pos[0]
            n = d / math.hypot(*d)
            dv = eng.vel[0] - eng.vel[1]
            rot = eng.omega[0] * r1 + eng.omega[1] * r2
        t = np.array([-n[1], n[0]])
        return float(dv @ t + rot)

    vt0 = tangential_slip()
    t_est = elastic_contact_time(contact, max(vn, 1e-9), diameter, diameter2, wall, shape, thickness)
    max_steps = int(200 * t_est / eng.dt) + 1000
    ts, alphas, forces = [0.0], [0.0], [0.0]
    prev_alpha = 0.0
    t_end = None
    touching = 0  # samples in contact
    for _ in range(max_steps):
        eng.run(1)
        alpha, _ = normal_state()
        ts.append(eng.t)
        alphas.append(alpha)
        forces.append(float(np.hypot(*eng.force[0])) if alpha > 0 else 0.0)
        touching += alpha > 0.0
        if alpha <= 0.0 and len(ts) > 2:
            # Linear interpolation of the overlap's zero crossing.
            t_end = ts[-2] + (ts[-1] - ts[-2]) * prev_alpha / (prev_alpha - alpha)
            break
        prev_alpha = alpha
    if t_end is None:
        raise SimulationError(f"the contact did not end within {max_steps} steps "
                           f"(dt = {eng.dt:.3g} s): the particles stick or the dt is far too small")
    far_side = eng.pos[0, 1] <= 0.0 if wall else eng.pos[1, 0] <= eng.pos[0, 0]
    if far_side:
        raise SimulationError(f"the particles passed through each other (in contact at {touching} "
                              f"of {eng.step} steps of dt = {eng.dt:.3g} s): no collision to measure; "
                              f"a smaller dt, a slower impact or a stiffer material")
    if touching == 0:
        raise SimulationError(f"the particles never overlapped in {eng.step} steps of dt = "
                              f"{eng.dt:.3g} s (an approach of {vn * eng.dt:.3g} m a step): no "
                              f"collision to measure; a faster impact or a larger dt")
    _, vn_after = normal_state()
    e_n = -vn_after / vn
    e_t = -tangential_slip() / vt0 if abs(vt0) > 0 else None
    omega1 = float(eng.omega[0]) if angle > 0 else None
    omega2 = float(eng.omega[1]) if angle > 0 and not wall else None
    return Collision(
        restitution=e_n, contact_time=t_end, max_overlap=float(_peak(ts, np.array(alphas))),
        max_force=float(_peak(ts, np.array(forces))), dt=eng.dt, steps=eng.step,
        tangential_restitution=e_t, angular_velocity=omega1, angular_velocity2=omega2,
        damping=contact.damping if contact.model == "elastic" else 0.0,
        yield_force=contact.yield_force if contact.model == "plastic" else math.inf,
        damping_ratio=contact.damping_ratio if contact.model == "restitution" else 0.0)


def elastic_max_overlap(contact, speed, diameter=SMALL_DIAMETER_M, diameter2=None, wall=False,
                        shape="sphere", thickness=None):
    """The undamped contact's deepest overlap at that speed (m): Hertz's for spheres, the line
    contact's for disks. A damped or plastic contact goes at least as deep."""
    m_star, r_star, r_sum, e_star = units.reference_pair(contact, diameter, diameter2, wall,
                                                          shape, thickness)
    if shape == "disk":
        return mat.line_max_overlap(m_star, r_sum, e_star, thickness, speed)
    return mat.hertz_max_overlap(m_star, r_star, e_star, speed)


def elastic_contact_time(contact, speed, diameter=SMALL_DIAMETER_M, diameter2=None, wall=False,
                         shape="sphere", thickness=None):
    """The undamped contact time of the pair: Hertz's for spheres, the line contact's for disks."""
    m_star, r_star, r_sum, e_star = units.reference_pair(contact, diameter, diameter2, wall,
                                                          shape, thickness)
    if shape == "disk":
        return mat.line_contact_time(m_star, r_sum, e_star, thickness, speed)
    return mat.hertz_contact_time(m_star, r_star, e_star, speed)
