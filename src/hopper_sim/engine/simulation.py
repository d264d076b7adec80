"""The engine in Python: particle state, walls, the scene's contact model (``contact.units``),
and the loop around the kernel."""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numba
import numpy as np

from .. import materials as mat
from ..contact.units import NORMAL_LAWS, SHAPES, TANGENTIAL_LAWS, ContactModel, time_step_safety  # noqa: F401
from ..errors import ParameterError, SimulationError, check_range  # noqa: F401 (re-exported)
from ..materials import particle_mass_inertia  # noqa: F401 (re-exported)
from ..thesis import STANDARD_GRAVITY
from . import kernel, team
from .neighbors import empty_pair_list, empty_scratch_rows, rebuild_lists, renumbered_pair_list
from .ordering import ORDERS, locality_order
from .timestep import TimeStepReport, auto_time_step, check_user_dt

WALL_SLOTS = 6
PARKING = (1.0e4, -1.0e4)  # m: where particles that have left are kept, out of every contact
INTEGRATORS = {"verlet": kernel.VERLET, "verlet_predicted": kernel.VERLET_PREDICTED, "euler": kernel.EXPLICIT_EULER}
# Damping ratio of the plates' face spring (kernel._plate_force): its ringing, held below the
# Coulomb limit, decays by a factor exp(-pi zeta / sqrt(1 - zeta^2)) = 6.1 a period.
PLATE_DAMPING_RATIO = 0.5


def sub_models(shape, contact: ContactModel, gravity=STANDARD_GRAVITY) -> tuple:
    """(disks, rolling resistance, plate friction, the plastic law, the restitution law, the
    constant tangential stiffness): what a scene's kernel is compiled with (``gravity``: its
    magnitude, which the plates' load is a fraction of). Each combination is its own compiled
    version of the kernel; neither law flagged is the elastic one, no constant k_t Mindlin's."""
    plates = (contact.plate_friction * contact.plate_load * gravity > 0.0
              or contact.plate_friction * contact.plate_wedge > 0.0)
    return (shape == "disk", contact.rolling_column >= 0, plates, contact.model == "plastic",
            contact.model == "restitution", contact.tangential == "constant")


def plate_stiffness(radius, contact: ContactModel) -> np.ndarray:
    """k_coef per particle: its face spring's stiffness k_p = k_coef N^(1/3) under a plate load
    N (both faces together; N / 2 on each).

    Each face is a Hertz contact of the particle's radius R on the plate (the walls' material:
    E* = ``contact.e_star_pw``), of contact radius a = (3 (N/2) R / (4 E*))^(1/3) and normal
    stiffness dF/dalpha = 2 E* a; Mindlin's tangential stiffness is the particle contacts' ratio
    (``materials.mindlin_stiffness_ratio``) of it, and the two faces, which move together, act
    as one spring of twice it: k_p = 4 ratio E* (3 R / (8 E*))^(1/3) N^(1/3)."""
    e_star = contact.e_star_pw
    ratio = mat.mindlin_stiffness_ratio(contact.poisson)
    return 4.0 * ratio * e_star * np.cbrt(3.0 * np.asarray(radius, float) / (8.0 * e_star))


@dataclass
class Walls:
    """Line segments (x0, y0, x1, y1); an end flagged as a corner acts as a point contact."""

    segments: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    corners: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.bool_))
    active: np.ndarray = field(default_factory=lambda: np.zeros(0, np.bool_))
    names: list = field(default_factory=list)

    def add(self, name, p0, p1, corner0=True, corner1=True):
        if np.hypot(p1[0] - p0[0], p1[1] - p0[1]) <= 0:
            raise ParameterError(f"wall {name!r} has zero length")
        self.segments = np.vstack([self.segments, [[p0[0], p0[1], p1[0], p1[1]]]])
        self.corners = np.vstack([self.corners, [[corner0, corner1]]]).astype(np.bool_)
        self.active = np.append(self.active, True)
        self.names.append(name)
        return len(self.names) - 1


class Engine:
    """A 2D soft-sphere DEM system: positions in the x-y plane, rotation about z.

    Per-particle arrays, ``alive``, ``remove``, ``pair_row`` and ``tangential_spring`` index
    slots; with ``sort_every`` > 0 the particles change slots every so many steps
    (``renumber``), and ``ids[slot]`` is the particle (its index as given) in each. ``by_id``
    and ``slots`` translate; what the engine reports (``max_overlap_particle``, the particle
    an error names) is by particle.

    ``time_step``: the scene's resolved TimeStepReport (``scene.build.time_step_report``), so
    that a run computes it once; without it (an engine built directly, as the tests and
    benchmarks do) the engine computes its own from the particles, ``safety`` and
    ``impact_speed``. ``dt``: a user's step, checked against either."""

    def __init__(self, pos, radius, contact: ContactModel, walls: Walls | None = None,
                 vel=None, omega=None, shape="sphere", thickness=None, gravity=(0.0, -STANDARD_GRAVITY),
                 dt=None, safety=None, impact_speed=1.0, time_step: TimeStepReport | None = None,
                 skin=None, skin_horizon=0,
                 integrator="verlet", threads=None, chunks=4, overlap_record=0.1,
                 overlap_check=0.3, overlap_limit=0.9, speed_limit=None, sort_every=0,
                 sort_order="rows"):
        contact.validate(shape)
        self.contact = contact
        self.shape, self.thickness = shape, thickness
        self.pos = np.ascontiguousarray(pos, float).reshape(-1, 2).copy()
        n = self.pos.shape[0]
        self.radius = np.ascontiguousarray(radius, float).reshape(n).copy()
        if n and self.radius.min() <= 0:
            raise ParameterError(f"diameter = {2 * self.radius.min()!r} is out of range: allowed (0, inf)")
        self.mass, self.inertia = particle_mass_inertia(self.radius, contact.density, shape, thickness)
        self.vel = np.zeros((n, 2)) if vel is None else np.array(vel, float).reshape(n, 2)
        self.omega = np.zeros(n) if omega is None else np.array(omega, float).reshape(n)
        self.force = np.zeros((n, 2))
        self.torque = np.zeros(n)
        # The plates' face spring, one for both faces (``plate_stiffness``); zeros where the
        # scene has no plates
        self.plate_xi = np.zeros((n, 2))
        # per particle: k_p's coefficient, and k_p, c_p at the weight's share (``_set_params``)
        self._plate_k = np.zeros((n, 3))
        self._plate_k[:, 0] = plate_stiffness(self.radius, contact)
        self.walls = walls if walls is not None else Walls()
        self.alive = np.arange(n, dtype=np.int64)
        # ids[slot]: the particle (its index as given) in that slot of every per-particle array;
        # the identity until the particles are renumbered by place (``renumber``)
        self.ids = np.arange(n, dtype=np.int64)
        self.gravity = gravity
        if integrator not in INTEGRATORS:
            raise ParameterError(f"integrator = {integrator!r}: allowed {', '.join(map(repr, INTEGRATORS))}")
        self.integrator = integrator
        sizes = np.unique(self.radius)
        if time_step is None:
            check_range("impact_speed", impact_speed, 0.0, None)
            m_sizes, _ = particle_mass_inertia(sizes, contact.density, shape, thickness)
            time_step = auto_time_step(sizes, m_sizes, contact.youngs, contact.poisson,
                                       contact.density, impact_speed,
                                       time_step_safety(contact.model, shape, safety), contact.wall_youngs,
                                       contact.wall_poisson, with_walls=len(self.walls.names) > 0,
                                       shape=shape, thickness=thickness)
        self.dt_report = time_step
        if dt is None:
            self.dt = self.dt_report.dt
        else:
            self.dt = check_range("dt", dt, 0.0, None)
            check_user_dt(self.dt, self.dt_report, stacklevel=2)  # warn at the caller of Engine()
        self.skin = 0.5 * 2 * sizes.min() if skin is None else check_range("skin", skin, 0.0, None)
        # Each particle's half skin grows by what it covers at its speed in skin_horizon steps
        # (0: one skin for all), up to the smallest diameter (a runaway must not blow up the cells).
        self.skin_horizon = int(check_range("neighbor.horizon", skin_horizon, 0, None, lo_open=False))
        self.skin_cap = 2.0 * sizes.min()
        # Renumbering by place every sort_every steps (0: never), at fixed steps rather than
        # at every so many rebuilds, so that the skin still changes no result; its grid's cells
        # are a largest diameter wide (``ordering.locality_order``).
        check_range("neighbor.sort_every", sort_every, 0, None, lo_open=False)
        if int(sort_every) != sort_every:
            raise ParameterError(f"neighbor.sort_every = {sort_every!r} is not a whole number of "
                                 f"steps: allowed 0 (never) or a positive integer")
        self.sort_every = int(sort_every)
        if sort_order not in ORDERS:
            raise ParameterError(f"neighbor.sort_order = {sort_order!r}: allowed {', '.join(map(repr, ORDERS))}")
        self.sort_order = sort_order
        self.sort_cell = 2.0 * sizes.max() if n else 1.0
        self._sorted_at = 0  # the step of the last renumbering (none at step 0)
        self.half_skin = np.full(n, 0.5 * self.skin)
        self._reach = np.zeros(n)  # scratch of the rebuild
        self.threads = numba.get_num_threads() if threads is None else int(threads)
        numba.set_num_threads(self.threads)
        # The work split is fixed by the scene, not by the threads: same result on any machine.
        self.chunks = int(check_range("chunks", chunks, 1, 256, lo_open=False))
        # zero between force calls (see the kernel); a fourth column for the plates' wedge only
        wedge = contact.plate_friction > 0.0 and contact.plate_wedge > 0.0
        self.fbuf = np.zeros((self.chunks, n, 4 if wedge else 3))
        self.ftouch = np.zeros((self.chunks, 2), np.int64)
        self._where = np.zeros(3)  # step, x, y of the deepest overlap within one kernel call
        self.worst = np.zeros((self.chunks, kernel.N_WORST))
        # The team's share of the chunks, by their measured costs (``team.plan``); no result
        # depends on it.
        self._owner = team.blocks(self.chunks, 1)
        self._owner_workers = 1
        self._chunk_cost = np.zeros((self.chunks, team.COST_COLUMNS), np.int64)
        self._cost_steps = 0
        self.history = contact.history_width  # floats of history per contact
        self.overlap_record = check_range("overlap.record", overlap_record, 0.0, 1.0)
        self.overlap_check = check_range("overlap.check", overlap_check, 0.0, 1.0)
        self.overlap_limit = check_range("overlap.limit", overlap_limit, 0.0, 1.0)
        self.speed_limit = speed_limit if speed_limit is not None else 100.0
        self._set_params()
        # Two sets of list buffers: a rebuild writes into the spare set and the sets swap.
        self.nb = empty_pair_list(n, 4 * n + 64, self.history)
        self._nb_spare = empty_pair_list(n, 4 * n + 64, self.history)
        self._rows = empty_scratch_rows(n, 8)
        self.wn = self._empty_wall_list(n)
        self._wn_spare = self._empty_wall_list(n)
        self.time_kernel = 0.0   # wall seconds in the compiled steps
        self.time_rebuild = 0.0  # wall seconds rebuilding the lists
        self.forced_rebuilds = 0 # rebuilds asked for by a change by hand (walls, kicks)
        self.pos_ref = self.pos.copy()
        self.t = 0.0
        self.step = 0
        self.rebuilds = 0
        self.max_overlap_seen = 0.0
        self.max_overlap_particle = -1
        self.max_overlap_time = math.nan
        self.max_overlap_position = (math.nan, math.nan)
        self.deep_contacts_max = 0       # most contacts beyond overlap_record at one step
        self.deep_contacts = 0           # that count at the last step
        self._resume = False
        # Velocity Verlet runs a call's steps in one parallel region (``kernel.advance_team``);
        # False: a parallel loop per phase (``kernel.advance``), as the other integrators do.
        self.team = integrator == "verlet"
        self.rebuild()
        self._forces_valid = False

    def _set_params(self):
        c = self.contact
        prm = np.zeros(kernel.N_FLOAT_PARAMS)
        prm[kernel.DT] = self.dt
        prm[kernel.GX], prm[kernel.GY] = self.gravity
        prm[kernel.ESTAR_PP], prm[kernel.ESTAR_PW] = c.e_star_pp, c.e_star_pw
        prm[kernel.BETA] = c.damping if c.model == "elastic" else 0.0
        prm[kernel.FYIELD] = c.yield_force if c.model == "plastic" else math.inf
        prm[kernel.GAMMA] = c.damping_ratio if c.model == "restitution" else 0.0
        prm[kernel.THICKNESS] = self.thickness if self.shape == "disk" else 0.0
        prm[kernel.MU_ROLL] = c.rolling_friction if c.rolling != "none" else 0.0
        prm[kernel.PLATE_ACCEL] = c.plate_friction * c.plate_load * math.hypot(*self.gravity)
        prm[kernel.PLATE_WEDGE] = c.plate_friction * c.plate_wedge
        prm[kernel.MU_PP], prm[kernel.MU_PW] = c.friction, c.wall_friction
        prm[kernel.KT_RATIO] = mat.mindlin_stiffness_ratio(c.poisson)
        prm[kernel.KT_REF] = c.tangential_reference_overlap
        prm[kernel.OVERLAP_RECORD] = self.overlap_record
        prm[kernel.OVERLAP_CHECK] = self.overlap_check
        prm[kernel.OVERLAP_LIMIT] = self.overlap_limit
        # Runaway: a deep contact closing fast enough to gain a tenth of the radius within the
        # shortest contact time the scene can have. Slow plastic flattening is far below it.
        prm[kernel.OVERLAP_RATE] = 0.1 / self.dt_report.hertz_time
        prm[kernel.V_LIMIT] = self.speed_limit
        iprm = np.zeros(kernel.N_INT_PARAMS, np.int64)
        iprm[kernel.INTEGRATOR] = INTEGRATORS[self.integrator]
        iprm[kernel.ROLL_COLUMN] = c.rolling_column
        self.prm, self.iprm = prm, iprm
        # The sub-models the scene uses, as the kernel's optional arguments (None: not compiled
        # in), each with its parameters.
        disks, rolling, plates, plastic, restitution, constant_kt = sub_models(
            self.shape, c, math.hypot(*self.gravity))
        plate_prm = np.zeros(kernel.N_PLATE_PARAMS)
        plate_prm[kernel.PL_LOAD] = c.plate_load * math.hypot(*self.gravity)
        plate_prm[kernel.PL_WEDGE] = c.plate_wedge
        plate_prm[kernel.PL_MU] = c.plate_friction
        plate_prm[kernel.PL_DAMPING] = 2.0 * PLATE_DAMPING_RATIO
        # k_p and c_p under the weight's share of the load alone, N = PL_LOAD m (``_plate_force``)
        weight_share = plate_prm[kernel.PL_LOAD] * self.mass
        self._plate_k[:, 1] = self._plate_k[:, 0] * np.cbrt(weight_share)
        self._plate_k[:, 2] = plate_prm[kernel.PL_DAMPING] * np.sqrt(self.mass * self._plate_k[:, 1])
        self.units = (np.array([prm[kernel.THICKNESS]]) if disks else None,
                      np.array([prm[kernel.MU_ROLL]]) if rolling else None,
                      plate_prm if plates else None,
                      np.array([prm[kernel.FYIELD]]) if plastic else None,
                      np.array([prm[kernel.GAMMA]]) if restitution else None,
                      np.array([prm[kernel.KT_REF]]) if constant_kt else None)

    def _units(self):
        """The sub-models' arguments of a kernel call: ``units`` with the plates' (parameters,
        the springs, their stiffness coefficients) where the scene has plates, so that a call
        always reads the engine's spring array as it stands (a restore may replace it)."""
        if self.units[2] is None:
            return self.units
        return self.units[:2] + ((self.units[2], self.plate_xi, self._plate_k),) + self.units[3:]

    def plate_spring_stiffness(self, i, load):
        """k_p (N/m) of particle i's face spring under the plate load ``load`` (N, both faces)."""
        return float(self._plate_k[i, 0] * load ** (1.0 / 3.0))

    def set_drag(self, drag):
        """Background viscous drag -drag * m * v (1/s); for settling a fill only."""
        self.prm[kernel.DRAG] = check_range("drag", drag, 0.0, None, lo_open=False)

    def set_gravity(self, gravity):
        """New gravity; the plates' load, a fraction of the weight, follows it."""
        drag = self.prm[kernel.DRAG]
        self.gravity = tuple(gravity)
        self._set_params()
        self.prm[kernel.DRAG] = drag

    @property
    def n(self):
        return self.pos.shape[0]

    def _empty_wall_list(self, n):
        return (-np.ones((n, WALL_SLOTS), np.int64), np.zeros((n, WALL_SLOTS)),
                np.zeros((n if self.history else 0, WALL_SLOTS, self.history)))

    def rebuild(self):
        """Rebuild the pair and wall lists at the current positions, carrying contact history."""
        started = _time.perf_counter()
        while True:
            longest, total, bad = rebuild_lists(self.pos, self.vel, self.radius, self.alive,
                                                self.skin, self.skin_horizon * self.dt,
                                                self.skin_cap, self.half_skin, self._reach,
                                                self._rows, self.nb, self._nb_spare,
                                                self.walls.segments, self.walls.corners,
                                                self.walls.active, self.wn, self._wn_spare)
            width = self._rows[1].size // max(self.n, 1)
            if longest <= width and total <= self._nb_spare[1].size:
                break
            # A row did not fit its scratch, or the rows the list: grow what was short, build again.
            if longest > width:
                self._rows = empty_scratch_rows(self.n, max(2 * width, longest + 4))
            if total > self._nb_spare[1].size:
                self._nb_spare = empty_pair_list(self.n, total + total // 4 + 64, self.history)
        if bad >= 0:
            raise SimulationError(f"particle {self.ids[bad]} touches more than {WALL_SLOTS} walls at once")
        self.nb, self._nb_spare = self._nb_spare, self.nb
        self.wn, self._wn_spare = self._wn_spare, self.wn
        self.pos_ref[:] = self.pos
        self.rebuilds += 1
        self.time_rebuild += _time.perf_counter() - started

    def pair_entries(self):
        """Number of pairs in the neighbour list's rows of the alive particles (the rows of
        particles removed since the last rebuild are still there until the next)."""
        start = self.nb[0]
        return int((start[self.alive + 1] - start[self.alive]).sum())

    def pair_row(self, i):
        """Particle i's partners j > i in the neighbour list, sorted (a view)."""
        start = self.nb[0]
        return self.nb[1][start[i]:start[i + 1]]

    def wall_entries(self):
        """Number of (particle, wall) slots in the wall list."""
        return int(np.count_nonzero(self.wn[0][self.alive] >= 0))

    def tangential_spring(self, i, j):
        """The tangential spring of the list entry of particles i and j (a wall: j = -1 - wall
        index), or None where the lists hold no such entry."""
        if j < 0:
            slots = np.flatnonzero(self.wn[0][i] == -1 - j)
            return float(self.wn[1][i, slots[0]]) if slots.size else None
        i, j = min(i, j), max(i, j)
        hit = np.flatnonzero(self.pair_row(i) == j)
        return float(self.nb[2][self.nb[0][i] + hit[0]]) if hit.size else None

    def invalidate(self):
        """Call after changing state by hand (velocities, walls, removals)."""
        if self._resume:
            raise RuntimeError("cannot change the state in the middle of a step")
        self.forced_rebuilds += 1
        self.rebuild()
        self._forces_valid = False

    def compute_forces(self):
        """Forces at the current state without advancing the tangential springs (dt = 0), so
        re-evaluating after a change by hand does not count a step twice."""
        prm = self.prm.copy()
        prm[kernel.DT] = 0.0
        no_step = (self.mass, self.mass, self.pos_ref, self.half_skin, 0.0, False,
                   np.empty(0, np.int64), np.empty(0))  # read by no one: the step is off
        kernel.compute_forces(self.pos, self.vel, self.omega, self.radius, self.mass, self.alive, *self.nb,
                         self.walls.segments, self.walls.corners, *self.wn, self.fbuf,
                         self.ftouch, self.force, self.torque, prm, self.iprm, self.worst, *self._units(),
                         *no_step, False)
        self._forces_valid = True

    def run(self, nsteps):
        """Advance nsteps steps; raises SimulationError on blow-up."""
        if not self._forces_valid:
            self.compute_forces()
        inv_m = 1.0 / self.mass
        inv_i = 1.0 / self.inertia
        units = self._units()
        left = nsteps
        while left > 0:
            if self.sort_every and not self._resume and self.step % self.sort_every == 0 \
                    and self.step != self._sorted_at:
                self.renumber()
                inv_m = 1.0 / self.mass
                inv_i = 1.0 / self.inertia
            # a call ends at the next renumbering's step (a call's end changes no bit)
            todo = left if not self.sort_every else min(left, self.sort_every - self.step % self.sort_every)
            started = _time.perf_counter()
            state = (self.pos, self.vel, self.omega, self.force, self.torque, self.radius, self.mass,
                     inv_m, inv_i, self.alive, self.pos_ref, self.half_skin, *self.nb,
                     self.walls.segments, self.walls.corners, *self.wn, self.fbuf, self.ftouch,
                     self.prm, self.iprm, todo, self._resume)
            status = kernel.TEAM_GAVE_UP
            if self.team:
                threads = numba.get_num_threads()
                self._share_chunks(min(threads, self.chunks))
                done, status, bad, ratio, ratio_part, deep_max, deep = kernel.advance_team(
                    *state, self._where, *units, threads, self._owner, self._chunk_cost)
                if status == kernel.TEAM_GAVE_UP:
                    self.team = False  # this threading layer cannot run them at once: for good
                self._cost_steps += done
            if status == kernel.TEAM_GAVE_UP:
                done, status, bad, ratio, ratio_part, deep_max, deep = kernel.advance(
                    *state, self.worst, self._where, *units)
            self.time_kernel += _time.perf_counter() - started
            if ratio > self.max_overlap_seen:
                self.max_overlap_seen = ratio
                self.max_overlap_particle = int(self.ids[ratio_part]) if ratio_part >= 0 else -1
                self.max_overlap_time = (self.step + int(self._where[0]) + 1) * self.dt
                self.max_overlap_position = (float(self._where[1]), float(self._where[2]))
            self.deep_contacts_max = max(self.deep_contacts_max, deep_max)
            self.deep_contacts = deep
            self.step += done
            self.t = self.step * self.dt
            left -= done
            if status == kernel.NEED_REBUILD:
                self.rebuild()
                self._resume = True
                continue
            self._resume = False
            if status != kernel.OK:
                self._blow_up(status, int(self.ids[bad]) if bad >= 0 else bad, ratio)
        return self

    # Renumbering by place --------------------------------------------------------------
    PER_PARTICLE = ("pos", "vel", "omega", "force", "torque", "radius", "mass", "inertia",
                    "plate_xi", "_plate_k", "half_skin", "_reach", "pos_ref", "ids")

    def renumber(self):
        """Renumber the particles by place (``ordering.locality_order``: the alive ones in
        ``sort_order``, rows of cells or a Hilbert curve, the departed ones after them) and rebuild the lists; every contact keeps
        its history. The results per particle (``by_id``) are those of the old numbering up to
        the order of the force sums. Done every ``sort_every`` steps by ``run``."""
        if self._resume:
            raise RuntimeError("cannot renumber in the middle of a step")
        self._permute(locality_order(self.pos, self.alive, self.n, self.sort_cell, self.sort_order))
        self._sorted_at = self.step
        self.rebuild()

    def _permute(self, order):
        """Move the particle in slot order[k] to slot k in every per-particle array, the
        neighbour and wall lists with their histories included (the lists then still hold
        every pair they held: a rebuild is not needed for the forces, only for locality)."""
        order = np.asarray(order, np.int64)
        new_slot = np.empty_like(order)
        new_slot[order] = np.arange(order.size)
        for name in self.PER_PARTICLE:
            a = getattr(self, name)
            a[...] = a[order]  # in place: whoever holds the array sees the new order
        self.alive = np.sort(new_slot[self.alive])
        total = int(self.nb[0][-1])
        if total > self._nb_spare[1].size:
            self._nb_spare = empty_pair_list(self.n, self.nb[1].size, self.history)
        renumbered_pair_list(self.nb, new_slot, self.radius, self.contact.rolling_column,
                             self._nb_spare)
        self.nb, self._nb_spare = self._nb_spare, self.nb
        self.wn = tuple(a[order] if a.shape[0] else a for a in self.wn)

    def by_id(self, a):
        """A per-particle array (one row per slot) in the particles' own order: row p is
        particle p's, whatever slot it sits in."""
        out = np.empty_like(a)
        out[self.ids] = a
        return out

    def slots(self, ids):
        """The slots of the particles ``ids``."""
        where = np.empty_like(self.ids)
        where[self.ids] = np.arange(self.n)
        return where[np.asarray(ids, np.int64)]

    def reorder_to(self, ids):
        """Renumber the particles so that slot k holds particle ids[k] (a permutation of
        0 ... n - 1): a checkpoint's numbering (``checkpoint.restore_engine``)."""
        self._permute(self.slots(ids))

    def _share_chunks(self, workers):
        """Share the chunks out among ``workers`` anew once PLAN_STEPS steps' costs are in (or
        at once, in even runs (``team.blocks``), if the thread count has changed)."""
        if workers != self._owner_workers:
            self._owner = team.blocks(self.chunks, workers)
            self._owner_workers = workers
            self._chunk_cost[:] = 0
            self._cost_steps = 0
        elif workers > 1 and self._cost_steps >= team.PLAN_STEPS:
            self._owner = team.plan(self._chunk_cost[:, 0], self._owner, workers)
            self._chunk_cost[:] = 0
            self._cost_steps = 0

    def _blow_up(self, status, particle, ratio):
        safe = min(0.5 * self.dt, self.dt_report.dt)
        times = (f"Hertz contact time {self.dt_report.hertz_time:.3g} s, Rayleigh time "
                 f"{self.dt_report.rayleigh_time:.3g} s")
        where = f"blow-up at step {self.step} (t = {self.t:.6g} s): particle {particle}"
        if status == kernel.OVERLAP:
            # Slow or fast, past this depth the contact law describes nothing physical.
            raise SimulationError(
                f"{where} has an overlap beyond overlap.limit = {self.overlap_limit:g} of the "
                f"smaller radius: the particles would pass through each other or the wall. The "
                f"load is more than this material can carry (raise material.youngs or, for the "
                f"plastic law, material.yield_force); with dt = {self.dt:.3g} s ({times}) it is "
                f"not a time-step problem unless dt is above {safe:.3g} s")
        if status == kernel.OVERLAP_RUNAWAY and self.dt <= self.dt_report.dt:
            # The automatic dt resolves the contact: the impact itself is beyond the law's range.
            raise SimulationError(
                f"{where} has a runaway overlap ({ratio:.3g} of the smaller radius and still closing "
                f"by more than a tenth of it per contact time) although dt = {self.dt:.3g} s resolves "
                f"the contact ({times}): the impact is too violent for the contact law at this "
                f"stiffness; a smaller dt (safe: {safe:.3g} s) will not change that, a stiffer "
                f"material (material.youngs) or slower impacts will")
        what = {kernel.NON_FINITE: "non-finite velocity",
                kernel.OVERLAP_RUNAWAY: f"runaway overlap ({ratio:.3g} of the smaller radius and still "
                                   f"closing by more than a tenth of it per contact time)",
                kernel.RUNAWAY: f"runaway speed (above {self.speed_limit:g} m/s)"}[status]
        raise SimulationError(f"{where} has a {what} with dt = {self.dt:.3g} s; a safe dt is "
                              f"{safe:.3g} s or less ({times})")

    def remove(self, indices):
        """Particles (slots) that leave the simulation: no work is done for them from now on.

        They are dropped from ``alive`` at once and parked at rest far from everything (each
        10 m from the next), so the list entries that still name them are open contacts until
        the next ordinary rebuild drops them: leaving costs neither a rebuild nor a force pass,
        and the result does not depend on when the next rebuild comes (so not on the skin).
        Their neighbours feel the forces of the step before they left once more, as in any
        explicit step.
        """
        idx = np.asarray(indices, np.int64)
        keep = np.ones(self.n, bool)
        keep[idx] = False
        self.alive = self.alive[keep[self.alive]]
        self.pos[idx, 0] = PARKING[0] + 10.0 * idx
        self.pos[idx, 1] = PARKING[1]
        self.vel[idx] = 0.0
        self.omega[idx] = 0.0
        self.force[idx] = 0.0
        self.torque[idx] = 0.0
        self.plate_xi[idx] = 0.0

    # Observables -----------------------------------------------------------------------
    def kinetic_energy(self, idx=None):
        a = self.alive if idx is None else idx
        return float(0.5 * np.sum(self.mass[a] * np.sum(self.vel[a] ** 2, axis=1))
                     + 0.5 * np.sum(self.inertia[a] * self.omega[a] ** 2))

    def momentum(self):
        a = self.alive
        return (self.mass[a, None] * self.vel[a]).sum(axis=0)

    def angular_momentum(self):
        """About the origin: orbital plus spin (z component)."""
        a = self.alive
        p = self.mass[a, None] * self.vel[a]
        return float(np.sum(self.pos[a, 0] * p[:, 1] - self.pos[a, 1] * p[:, 0])
                     + np.sum(self.inertia[a] * self.omega[a]))
