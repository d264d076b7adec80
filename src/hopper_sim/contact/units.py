"""The contact sub-models as units, and the contact model a scene composes from them.

A unit declares its parameters (with units and ranges), the width of the history each contact
keeps for it, and, for a normal law, which particle shapes it serves and how its free
coefficient follows from a target restitution. The kernel's branch for a unit is in
``contact.dispatch``; the scene schema, ``hopper-sim collide``, the CLI and the workflow's model
list are checked against the tables here (tests/test_contact_units.py). Adding a law is one
unit here, one branch in ``contact.dispatch`` and its tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit

from .. import materials as mat
from ..errors import ParameterError, check_range
from ..memo import stored
from ..thesis import SMALL_DIAMETER_M
from . import laws
from .dispatch import normal_force


@dataclass(frozen=True)
class Parameter:
    """A ContactModel field a unit reads: unit, allowed range (None: unbounded), meaning."""

    name: str
    scene_key: str          # where a scene config sets it
    unit: str
    lo: float | None
    hi: float | None
    doc: str
    lo_open: bool = False
    hi_open: bool = False

    def check(self, value):
        # An infinite F_y (a law that never yields) is the one infinity a default may hold.
        return check_range(self.name, value, self.lo, self.hi, lo_open=self.lo_open,
                           hi_open=self.hi_open, allow_inf=self.name == "yield_force")


@dataclass(frozen=True)
class NormalLaw:
    name: str
    code: int
    shapes: tuple
    history: int            # floats of per-contact history
    parameters: tuple
    calibrated: str | None  # the parameter fitted to a target restitution, if any
    source: str
    calibrate: object = field(default=None, compare=False, repr=False)
    # Default dt = safety x min(contact time, Rayleigh time), per shape: the cheapest of
    # 0.2, 0.125, 0.1, 0.05, 0.04 whose restitution stays within 1 % of a finely resolved
    # collision's at 0.1-2 m/s, pair and wall (docs/model.md#time-step). A damping force that
    # starts with a jump at first touch (the restitution law; on disks even more) converges at
    # first order.
    safety: dict = field(default_factory=dict)


@dataclass(frozen=True)
class TangentialLaw:
    name: str
    code: int
    parameters: tuple
    source: str


@dataclass(frozen=True)
class RollingLaw:
    name: str
    history: int
    parameters: tuple
    source: str


# Head-on collision of one contact, integrated to 1e-11 --------------------------------------

def head_on(law, shape, contact, speed, m_star, r_star, r_sum, e_star, thickness=0.0, peak=True):
    """Normal restitution, contact time and peak overlap of one head-on impact under ``law``
    (an elastic-history-free normal law), from the kernel's own force function.

    The ODE m* alpha'' = -F(alpha, alpha') is integrated with DOP853 to a relative 1e-11; the
    contact ends when the overlap returns to zero (the force is clamped at zero, so a strongly
    damped contact may let go before). The peak overlap needs the dense output of every step,
    a fifth of the cost: without ``peak`` it is NaN (the steps, and so e and the contact time,
    are the same either way)."""
    from scipy.integrate import solve_ivp  # here: a run whose fit is stored never imports it

    kn = mat.hertz_stiffness(e_star, r_star)
    hist = np.zeros((1, 3))
    beta, gamma = contact.damping, contact.damping_ratio
    code, geo = NORMAL_LAWS[law].code, SHAPES[shape]

    def rhs(_t, y):
        return _head_on_rhs(y[0], y[1], code, geo, kn, e_star, thickness, r_sum, m_star, beta,
                            gamma, hist)

    def separated(_t, y):
        return y[0]
    separated.terminal, separated.direction = True, -1
    if geo == laws.DISK:
        t_scale = mat.line_contact_time(m_star, r_sum, e_star, thickness, speed)
        a_scale = mat.line_max_overlap(m_star, r_sum, e_star, thickness, speed)
    else:
        t_scale = mat.hertz_contact_time(m_star, r_star, e_star, speed)
        a_scale = mat.hertz_max_overlap(m_star, r_star, e_star, speed)
    sol = solve_ivp(rhs, (0.0, 200 * t_scale), [0.0, speed], method="DOP853", events=separated,
                    rtol=1e-11, atol=[1e-13 * a_scale, 1e-13 * speed], max_step=t_scale / 50,
                    dense_output=peak)
    if not sol.t_events[0].size:
        raise ParameterError(f"{law}: the contact at {speed} m/s does not end (the particles stick)")
    t_end = float(sol.t_events[0][0])
    v_end = float(sol.y_events[0][0][1])
    if not peak:
        return -v_end / speed, t_end, math.nan
    ts = np.linspace(0.0, t_end, 2001)
    return -v_end / speed, t_end, float(sol.sol(ts)[0].max())


@njit(cache=True)
def _head_on_rhs(alpha, alpha_dot, code, geo, kn, e_star, thickness, r_sum, m_star, beta, gamma,
                 hist):
    """(alpha', alpha'') of the head-on impact: compiled, because the integrator calls it about
    a thousand times per impact, and one call with the force inlined costs about a tenth of
    calling the force's own dispatcher from Python (``reduced_mass(m_star, 0)`` is m_star)."""
    a = max(alpha, 0.0)
    f = normal_force(code, geo, a, alpha_dot, kn, e_star, thickness, r_sum, m_star, 0.0, beta,
                     gamma, math.inf, hist, 0)[0] if a > 0.0 else 0.0
    return alpha_dot, -f / m_star


def reference_pair(contact, diameter, diameter2, wall, shape, thickness):
    """(m*, R*, R1 + R2 or R, E*) of the pair (or particle and wall) a calibration is met on."""
    r1 = diameter / 2
    r2 = (diameter if diameter2 is None else diameter2) / 2
    m1 = float(mat.particle_mass_inertia(r1, contact.density, shape, thickness)[0])
    if wall:
        return m1, r1, r1, contact.e_star_pw
    m2 = float(mat.particle_mass_inertia(r2, contact.density, shape, thickness)[0])
    return mat.effective_mass(m1, m2), mat.effective_radius(r1, r2), r1 + r2, contact.e_star_pp


def _fit_by_collision(contact, name, law, target, speed, pair, hi0):
    """The value of ``name`` that gives restitution ``target`` at ``speed`` (root of e - target;
    e falls monotonically with more damping)."""
    from scipy.optimize import brentq

    check_range("target restitution", target, 0.0, 1.0, hi_open=True)
    check_range("at-speed", speed, 0.0, None)
    shape = pair.get("shape", "sphere")
    thickness = pair.get("thickness") or 0.0
    m_star, r_star, r_sum, e_star = reference_pair(
        contact, pair.get("diameter", SMALL_DIAMETER_M), pair.get("diameter2"), pair.get("wall", False),
        shape, thickness)

    def e_of(value):
        c = replace(contact, **{name: value})
        return head_on(law, shape, c, speed, m_star, r_star, r_sum, e_star, thickness,
                       peak=False)[0] - target

    hi = hi0(m_star, r_star, r_sum, e_star, thickness, speed)
    while e_of(hi) > 0:
        hi *= 2.0
        if hi > 1e6 * hi0(m_star, r_star, r_sum, e_star, thickness, speed):
            raise ParameterError(f"no {name} reaches restitution {target} at {speed} m/s")
    return brentq(e_of, 0.0, hi, xtol=1e-12 * hi, rtol=1e-12)


@stored
def damping_for_restitution(contact, target, speed, **pair):
    """β of the elastic law (F = F_el + β α α̇) giving restitution ``target`` at ``speed``."""
    def scale(m_star, r_star, r_sum, e_star, thickness, v):
        a_max = mat.hertz_max_overlap(m_star, r_star, e_star, v)
        return mat.hertz_stiffness(e_star, r_star) * math.sqrt(a_max) / v
    return _fit_by_collision(contact, "damping", "elastic", target, speed, pair, scale)


@stored
def damping_ratio_for_restitution(contact, target, speed, **pair):
    """γ of the constant-restitution law giving ``target`` at ``speed``. For spheres the answer
    does not depend on speed, pair or wall (the ODE has no scale); for disks it does weakly."""
    return _fit_by_collision(contact, "damping_ratio", "restitution", target, speed, pair,
                             lambda *a: 1.0)


@stored
def yield_force_for_restitution(contact, target, speed, diameter=SMALL_DIAMETER_M, diameter2=None,
                                wall=False, shape="sphere", thickness=None):
    """F_y giving restitution ``target`` at ``speed``: inverts Thornton & Ning's closed form,
    which this engine's plastic law reproduces (tests/test_contact_laws.py)."""
    from scipy.optimize import brentq

    check_range("target restitution", target, 0.0, 1.0, hi_open=True)
    check_range("at-speed", speed, 0.0, None)
    m_star, r_star, _, e_star = reference_pair(contact, diameter, diameter2, wall, shape,
                                                thickness)
    kn = mat.hertz_stiffness(e_star, r_star)
    # e(V_i/V_y) falls monotonically from 1 at V_i = V_y.
    ratio = brentq(lambda x: mat.thornton_ning_restitution(x, 1.0) - target, 1.0 + 1e-12, 1e12,
                   xtol=1e-14, rtol=1e-14)
    v_y = speed / ratio
    return (5.0 * m_star * v_y**2 * kn ** (2.0 / 3.0) / 4.0) ** 0.6


# The tables -----------------------------------------------------------------------------

MATERIAL = (
    Parameter("youngs", "material.youngs", "Pa", 0.0, None, "Young's modulus of the particles", lo_open=True),
    Parameter("poisson", "material.poisson", "1", -1.0, 0.5, "Poisson's ratio of the particles", lo_open=True),
    Parameter("density", "particles.density", "kg m-3", 0.0, None, "particle density", lo_open=True),
    Parameter("wall_poisson", "walls.poisson", "1", -1.0, 0.5, "Poisson's ratio of the walls", lo_open=True),
)
DAMPING = Parameter("damping", "material.damping", "kg m-1 s-1", 0.0, None, "β of F = F_el + β α α̇ (thesis eq. 2.5)")
YIELD = Parameter("yield_force", "material.yield_force", "N", 0.0, None, "F_y, Thornton & Ning's yield force",
                  lo_open=True)
DAMPING_RATIO = Parameter("damping_ratio", "material.damping_ratio", "1", 0.0, None,
                          "γ of F = F_el + γ sqrt(m* dF_el/dα) α̇ (constant restitution)")
FRICTION = (Parameter("friction", "friction.particle", "1", 0.0, None, "μ particle-particle"),
            Parameter("wall_friction", "friction.wall", "1", 0.0, None, "μ particle-wall"))
REFERENCE_OVERLAP = Parameter("tangential_reference_overlap", "material.tangential_reference_overlap", "1", 0.0, 1.0,
                              "α_ref / R* at which the constant k_t0 is taken", lo_open=True)
ROLLING_FRICTION = Parameter("rolling_friction", "rolling.friction", "1", 0.0, None,
                             "μ_r: the rolling torque is capped at μ_r R* F_n")
PLATES = (
    Parameter("plate_friction", "plates.friction", "1", 0.0, None, "μ_p of the particles on the front and back plates"),
    Parameter("plate_load", "plates.load", "1", 0.0, 1.0, "plate load N as a fraction of the particle's weight"),
    Parameter("plate_wedge", "plates.wedge", "1", 0.0, 1.0,
              "further plate load per unit of the particle's normal contact forces (disks wedged "
              "between the plates)"),
)

SHAPES = {"sphere": laws.SPHERE, "disk": laws.DISK}

NORMAL_LAWS = {
    "elastic": NormalLaw(
        "elastic", laws.ELASTIC, ("sphere", "disk"), 0, (DAMPING,), "damping",
        "thesis eq. 2.5: Hertz (disks: line contact) + β α α̇", damping_for_restitution,
        # Disks (the calibration's scenes): 0.125 is the largest whose restitution error stays
        # below 1 % (0.96 % at most over 0.05-3 m/s, pair and wall; 0.15 reaches 1.4 %) and
        # whose discharge rate, jams and stop time with plates differ from half the step by
        # less than the seeds resolve (docs/model.md#disk-time-step). Velocity Verlet:
        # verlet_predicted halves the contact-time error but doubles the restitution's.
        {"sphere": 0.2, "disk": 0.125}),
    "plastic": NormalLaw(
        "plastic", laws.PLASTIC, ("sphere",), laws.PLASTIC_HISTORY, (YIELD,), "yield_force",
        "Thornton & Ning (1998), thesis eqs. 2.6-2.8", yield_force_for_restitution,
        {"sphere": 0.2}),
    "restitution": NormalLaw(
        "restitution", laws.RESTITUTION, ("sphere", "disk"), 0, (DAMPING_RATIO,), "damping_ratio",
        "Hertz (disks: line contact) + γ sqrt(m* k_n') α̇: LIGGGHTS coefficientRestitution, "
        "LAMMPS damping coeff_restitution", damping_ratio_for_restitution,
        {"sphere": 0.1, "disk": 0.04}),
}
TANGENTIAL_LAWS = {
    "mindlin": TangentialLaw("mindlin", laws.TANGENTIAL_MINDLIN, (),
                             "k_t = (1-ν)/(1-ν/2) dF_n/dα (thesis eq. 2.10), Coulomb cap"),
    "constant": TangentialLaw("constant", laws.TANGENTIAL_CONSTANT, (REFERENCE_OVERLAP,),
                              "the same k_t taken at α_ref, Coulomb cap"),
}
ROLLING_LAWS = {
    "none": RollingLaw("none", 0, (), "no rolling resistance (thesis)"),
    "epsd2": RollingLaw("epsd2", 1, (ROLLING_FRICTION,),
                        "elastic-plastic rolling spring, k_r = 2.25 μ_r² R*² k_n (LIGGGHTS "
                        "rolling_friction epsd2; Iwashita & Oda 1998)"),
}
# Face friction on the plates is a body force, not a contact: no history.


@dataclass
class ContactModel:
    """A scene's contact model: a normal law, a tangential law, a rolling law and the plates,
    with their parameters (SI). β, F_y and γ are given directly here; ``calibrated`` fits the
    law's one free coefficient to a target restitution."""

    model: str = "plastic"           # a key of NORMAL_LAWS
    youngs: float = 4.8e6
    poisson: float = 0.5
    density: float = 1035.0
    wall_youngs: float = math.inf    # rigid wall by default
    wall_poisson: float = 0.0
    damping: float = 0.0             # β of the elastic law, kg m^-1 s^-1
    yield_force: float = math.inf    # F_y of the plastic law, N
    damping_ratio: float = 0.0       # γ of the constant-restitution law
    friction: float = 0.5            # μ particle-particle
    wall_friction: float = 0.5       # μ particle-wall
    tangential: str = "mindlin"      # a key of TANGENTIAL_LAWS
    tangential_reference_overlap: float = 0.01
    rolling: str = "none"            # a key of ROLLING_LAWS
    rolling_friction: float = 0.0
    plate_friction: float = 0.0
    plate_load: float = 0.0
    plate_wedge: float = 0.0

    def validate(self, shape="sphere"):
        law = _choice("model", self.model, NORMAL_LAWS)
        _choice("tangential", self.tangential, TANGENTIAL_LAWS)
        _choice("rolling", self.rolling, ROLLING_LAWS)
        if shape not in law.shapes:
            raise ParameterError(
                f"model = {self.model!r} is not defined for shape {shape!r}: allowed "
                f"{', '.join(repr(n) for n, u in NORMAL_LAWS.items() if shape in u.shapes)} "
                f"(Thornton & Ning's yield construction rests on the Hertz point-contact "
                f"pressure; a line contact would need a law of its own)")
        # Every unit's parameters, used or not: a negative β is wrong in any scene.
        for p in all_parameters():
            p.check(getattr(self, p.name))
        if self.wall_youngs != math.inf:
            check_range("wall_youngs", self.wall_youngs, 0.0, None)
        return self

    @property
    def history_width(self):
        """Floats of history per contact: the normal law's, then the rolling law's."""
        return NORMAL_LAWS[self.model].history + ROLLING_LAWS[self.rolling].history

    @property
    def rolling_column(self):
        """History column of the rolling torque, -1 if the scene has no rolling resistance."""
        return NORMAL_LAWS[self.model].history if ROLLING_LAWS[self.rolling].history else -1

    @property
    def e_star_pp(self):
        return mat.effective_modulus(self.youngs, self.poisson, self.youngs, self.poisson)

    @property
    def e_star_pw(self):
        return mat.effective_modulus(self.youngs, self.poisson, self.wall_youngs, self.wall_poisson)


def all_parameters():
    """Every parameter of every unit, once each, in table order."""
    seen = {}
    for p in MATERIAL + FRICTION + PLATES:
        seen[p.name] = p
    for table in (NORMAL_LAWS, TANGENTIAL_LAWS, ROLLING_LAWS):
        for unit in table.values():
            for p in unit.parameters:
                seen[p.name] = p
    return tuple(seen.values())


def time_step_safety(model, shape, safety=None):
    """The scene's safety if given, else the normal law's default for the shape."""
    return NORMAL_LAWS[model].safety[shape] if safety is None else safety


def _choice(name, value, table):
    if value not in table:
        raise ParameterError(f"{name} = {value!r}: allowed {', '.join(map(repr, table))}")
    return table[value]


def calibrated(contact: ContactModel, target, speed, **pair) -> ContactModel:
    """A copy of ``contact`` whose normal law's free coefficient gives ``target`` at ``speed``
    on the pair described by ``pair`` (diameter, diameter2, wall, shape, thickness)."""
    law = NORMAL_LAWS[contact.model]
    return replace(contact, **{law.calibrated: law.calibrate(contact, target, speed, **pair)})
