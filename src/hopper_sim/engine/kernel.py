"""The compiled step: velocity Verlet (or explicit Euler), forces from the contact laws.

Integrators: velocity Verlet (forces from the half-step velocity, as LAMMPS does); the same with
velocity-dependent forces (damping, tangential spring) from a predicted full-step velocity
v(n+1/2) + dt/2 a(n) (Groot & Warren's modified Verlet with lambda = 1); and explicit Euler,
the work-precision study's first-order, non-symplectic comparison. Symplectic Euler is not
offered: it is leapfrog with the velocities sampled half a step apart.

One call advances up to ``nsteps`` steps and returns early when the neighbour list must be
rebuilt (resume mid-step after the rebuild) or when the run blows up. Work is split into
``nchunk`` fixed slices of the alive particles (a scene setting, never the thread count), each
with its own force buffer, reduced in a fixed order: the result is bit-identical for a given
chunk count on any number of threads. Velocity Verlet runs a call in one parallel region, its
workers meeting at barriers between the phases of a step (``advance_team``, ``team``); the
other integrators start a parallel loop per phase (``advance``). Both run the same per-chunk
functions. A scene's laws and sub-models are compiled in, those it does not use left out
(docs/model.md#contact-laws); their forces come from ``contact.dispatch``.

Deep overlaps are told from numerical runaway. A contact deeper than ``OVERLAP_RECORD`` of the
smaller radius is counted; one deeper than ``OVERLAP_CHECK`` that is still closing fast enough
to gain a tenth of that radius within a contact time (``OVERLAP_RATE``, 1/s) is a runaway; any
contact deeper than ``OVERLAP_LIMIT`` stops the run, because particles would pass through each
other or the wall. A soft elasto-plastic contact that flattens slowly under a steady load is the
law's own answer, not an error.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..contact.laws import PL_ALPHA_MAX, plate_spring_force
from . import team
from .pair import pair_contact, scene_laws, unit_normal
from .neighbors import segment_contact

# Float parameters, prm[...]
DT, GX, GY, ESTAR_PP, ESTAR_PW, BETA, FYIELD, MU_PP, MU_PW, KT_RATIO, KT_REF, \
    OVERLAP_RECORD, OVERLAP_CHECK, OVERLAP_LIMIT, OVERLAP_RATE, V_LIMIT, DRAG, GAMMA, THICKNESS, \
    MU_ROLL, PLATE_ACCEL, PLATE_WEDGE = range(22)
N_FLOAT_PARAMS = 22
# Integer parameters, iprm[...]: the integrator and the history column of the rolling torque
# (-1: off). The laws themselves are the sub-model arguments (``pair.scene_laws``).
INTEGRATOR, ROLL_COLUMN = range(2)
N_INT_PARAMS = 2
# The plates' parameters, plates[0][...] (see ``_plate_force``): the load per unit of mass
# (plates.load times g), the load per unit of normal contact force (plates.wedge), mu_p, and
# twice the face dashpot's damping ratio
PL_LOAD, PL_WEDGE, PL_MU, PL_DAMPING = range(4)
N_PLATE_PARAMS = 4
VERLET, EXPLICIT_EULER, VERLET_PREDICTED = 0, 1, 2

# A pre-test's slack: below a threshold by more than round-off, a ratio is not worth a division.
LOOSE = 1.0 - 1e-9

# Status codes
OK, NEED_REBUILD, NON_FINITE, OVERLAP, RUNAWAY, OVERLAP_RUNAWAY, TEAM_GAVE_UP = range(7)
# Per-chunk diagnostics, worst[c, ...]: deepest overlap ratio, its particle and where it was,
# contacts deeper than OVERLAP_RECORD, and the first particle of a contact past the limit or
# running away.
W_RATIO, W_PART, W_DEEP, W_BAD, W_BAD_KIND, W_X, W_Y = range(7)
N_WORST = 7


@njit(cache=True, inline="always")
def _chunk(c, nchunk, n):
    return c * n // nchunk, (c + 1) * n // nchunk


@njit(cache=True, inline="always")
def _deep_overlap(ratio, closing_speed, r_min, limit, rate):
    """For a contact past the check depth: OVERLAP past the limit, OVERLAP_RUNAWAY while it is
    still closing by ``rate`` radii per second, else OK (the law's quasi-static answer)."""
    if ratio > limit:
        return OVERLAP
    if closing_speed > rate * r_min:
        return OVERLAP_RUNAWAY
    return OK


@njit(cache=True, inline="always")
def _record_overlap(alpha, r_min, closing_speed, i, x, y, deepest, n_deep, bad, bad_kind,
                    rec_thr, check_thr, limit_thr, rate):
    """One contact's overlap (particle i, at x, y) into the chunk's diagnostics: ``deepest`` =
    (ratio, particle, x, y) of the deepest, the deep contacts, the first bad one; returns them
    updated. The ratio to the smaller radius is divided out only where it may count: the loose
    pre-test lets every ratio the exact tests take through."""
    if alpha > LOOSE * min(deepest[0], rec_thr) * r_min:
        ratio = alpha / r_min
        if ratio > deepest[0]:
            deepest = (ratio, i, x, y)
        if ratio > rec_thr:
            n_deep += 1
            if ratio > check_thr and bad < 0:
                kind = _deep_overlap(ratio, closing_speed, r_min, limit_thr, rate)
                if kind != OK:
                    bad, bad_kind = i, kind
    return deepest, n_deep, bad, bad_kind


@njit(cache=True, inline="always")
def _first_bad(worst):
    """The first chunk with a contact past the limit or running away (``worst``), or -1."""
    for c in range(worst.shape[0]):
        if worst[c, W_BAD] >= 0.0:
            return c
    return -1


@njit(cache=True, inline="always")
def _unhealthy_end(bad_end):
    """(status, particle) of the first chunk whose step closed on an unhealthy velocity
    (``bad_end``, see ``compute_forces``), or (OK, -1)."""
    for c in range(bad_end.size):
        b = bad_end[c]
        if b != -1:
            return (NON_FINITE if b < -1 else RUNAWAY), (b if b >= 0 else -2 - b)
    return OK, -1


@njit(cache=True, inline="always")
def _tally(worst, s, worst_ratio, worst_part, where, record):
    """Step s's chunk diagnostics: returns (the deepest overlap ratio so far, its particle, the
    step's contacts deeper than OVERLAP_RECORD); where ``record``, ``where`` gets (s, x, y) of a
    new deepest (at the forces: a fused pass has moved on since)."""
    deep = 0
    for c in range(worst.shape[0]):
        deep += int(worst[c, W_DEEP])
        if worst[c, W_RATIO] > worst_ratio:
            worst_ratio = worst[c, W_RATIO]
            worst_part = int(worst[c, W_PART])
            if record:
                where[0] = s
                where[1] = worst[c, W_X]
                where[2] = worst[c, W_Y]
    return worst_ratio, worst_part, deep


@njit(cache=True, inline="always")
def _all_below(vmax2, v2lim):
    """Every chunk's largest v^2 within the limit (False for NaN too)."""
    for c in range(vmax2.size):
        if not vmax2[c] <= v2lim:
            return False
    return True


@njit(cache=True)
def _chunk_forces(c, pos, vel, omega, radius, mass, alive, nb_start, nb_j, nb_xi, nb_pl, nb_geo,
                  walls, corners, wn_idx, wn_xi, wn_pl, fbuf, ftouch, prm, iprm, worst, disks,
                  rolling, plates, plastic, restitution, constant_kt):
    """Chunk c's share of the force pass (see ``compute_forces``): its particles' contacts into
    fbuf[c], the range of particle indices it wrote into ftouch[c], its overlaps into worst[c].

    The normal and tangential laws are known when this is compiled (``plastic``,
    ``restitution``, ``constant_kt``: see ``Engine``), so the contact loop holds only the
    scene's own branches: the values it carries then stay in registers (the static bed 6-9 %
    faster than with the laws read at run time). Each contact's forces are
    ``pair.pair_contact``'s, which the force-chain pictures call too."""
    nchunk = fbuf.shape[0]
    n = alive.size
    dt = prm[DT]
    laws = scene_laws(prm[BETA], prm[KT_RATIO], iprm[ROLL_COLUMN], disks, rolling, plastic,
                      restitution, constant_kt)
    uses_mass = restitution is not None
    n_hist = np.uint64(nb_pl.shape[1])  # (unsigned, as the indices below)
    e_pp, e_pw = prm[ESTAR_PP], prm[ESTAR_PW]
    mu_pp, mu_pw = prm[MU_PP], prm[MU_PW]
    kn_pp0 = 4.0 / 3.0 * e_pp
    kn_pw0 = 4.0 / 3.0 * e_pw
    rec_thr, check_thr, limit_thr, rate = prm[OVERLAP_RECORD], prm[OVERLAP_CHECK], \
        prm[OVERLAP_LIMIT], prm[OVERLAP_RATE]
    has_walls = walls.shape[0] > 0
    wedge = plates is not None and fbuf.shape[2] > 3
    buf = fbuf[c]
    lo, hi = _chunk(c, nchunk, n)
    t_lo, t_hi = pos.shape[0], -1
    deepest = (0.0, -1, 0.0, 0.0)
    n_deep = 0
    bad, bad_kind = -1, 0
    for k in range(lo, hi):
        # Indices loaded from memory index as unsigned: numba then leaves out the
        # negative-index wraparound it adds to every access (identical results). The
        # signed copies serve arithmetic: numba takes int64 with uint64 to a float.
        i_s = alive[k]
        i = np.uint64(i_s)
        xi_, yi_, ri, mi = pos[i, 0], pos[i, 1], radius[i], mass[i]
        vxi, vyi, wi = vel[i, 0], vel[i, 1], omega[i]
        fxi = fyi = ti = fni = 0.0
        t_lo, t_hi = min(t_lo, i_s), max(t_hi, i_s)
        for es in range(nb_start[i], nb_start[i_s + 1]):
            e = np.uint64(es)
            js = nb_j[e]
            j = np.uint64(js)
            rj = radius[j]
            dx = pos[j, 0] - xi_
            dy = pos[j, 1] - yi_
            rsum = ri + rj
            d2 = dx * dx + dy * dy
            if d2 >= rsum * rsum:
                # Contact open (or never formed): its history is forgotten. Most such
                # entries hold zeros already; reading them is cheaper than writing them.
                if nb_xi[e] != 0.0:
                    nb_xi[e] = 0.0
                if plastic is not None:
                    # A plastic contact's largest overlap is set at its first closed step, and
                    # every column (the rolling torque's too) is written only while it is
                    # closed: the whole row is zero while that one is, and one test does.
                    if nb_pl[e, PL_ALPHA_MAX] != 0.0:
                        for h in range(n_hist):
                            nb_pl[e, h] = 0.0
                else:
                    for h in range(n_hist):
                        if nb_pl[e, h] != 0.0:
                            nb_pl[e, h] = 0.0
                continue
            d = math.sqrt(d2)
            alpha = rsum - d
            nx, ny = unit_normal(dx, dy, d)
            t_lo, t_hi = min(t_lo, js), max(t_hi, js)
            # The pair's fixed geometry (the radii's ratio, sqrt R*) is read from its list
            # entry: divisions and square roots are the slowest of the contact's operations.
            share_i = nb_geo[e, 0]  # particle i's share of the centre distance, r_i / r_sum
            r_star = rj * share_i
            kn = kn_pp0 * nb_geo[e, 1]  # nb_geo[e, 1] = sqrt(r_star)
            # Lever arms to the contact point split the centre distance in the ratio of the
            # radii, so that they add up to d: angular momentum is then conserved exactly.
            li = d * share_i
            lj = d - li
            # the partner's mass only where the law reads it: one memory load less per contact
            closing, fn, ft, m_r, xi = pair_contact(
                laws, rolling, alpha, nx, ny, vxi - vel[j, 0], vyi - vel[j, 1], wi, li, omega[j],
                lj, kn, e_pp, rsum, r_star, mi, mass[j] if uses_mass else 1.0, mu_pp, dt,
                nb_xi[e], nb_pl, e)
            deepest, n_deep, bad, bad_kind = _record_overlap(
                alpha, min(ri, rj), closing, i_s, xi_, yi_, deepest, n_deep, bad,
                bad_kind, rec_thr, check_thr, limit_thr, rate)
            fx, fy = -fn * nx, -fn * ny
            if wedge:
                fni += fn
                buf[j, 3] += fn
            if mu_pp > 0.0:
                nb_xi[e] = xi
                fx -= ft * ny
                fy += ft * nx
                ti += li * ft
                buf[j, 2] += lj * ft
            if rolling is not None:
                ti += m_r
                buf[j, 2] -= m_r
            fxi += fx
            fyi += fy
            buf[j, 0] -= fx
            buf[j, 1] -= fy
        if has_walls:
            for ss in range(wn_idx.shape[1]):
                s = np.uint64(ss)
                w_s = wn_idx[i, s]
                if w_s < 0:
                    break
                w = np.uint64(w_s)
                d, qx, qy = segment_contact(xi_, yi_, walls[w, 0], walls[w, 1], walls[w, 2],
                                            walls[w, 3], corners[w, 0], corners[w, 1])
                if d >= ri or d <= 0.0:
                    wn_xi[i, s] = 0.0
                    for h in range(n_hist):
                        wn_pl[i, s, h] = 0.0
                    continue
                alpha = ri - d
                nx, ny = unit_normal(qx - xi_, qy - yi_, d)
                kn = kn_pw0 * math.sqrt(ri)
                # the contact point is on the wall, d from the centre
                closing, fn, ft, m_r, xi = pair_contact(
                    laws, rolling, alpha, nx, ny, vxi, vyi, wi, d, 0.0, 0.0, kn, e_pw, ri, ri,
                    mi, 0.0, mu_pw, dt, wn_xi[i, s], wn_pl[i], s)
                deepest, n_deep, bad, bad_kind = _record_overlap(
                    alpha, ri, closing, i_s, xi_, yi_, deepest, n_deep, bad,
                    bad_kind, rec_thr, check_thr, limit_thr, rate)
                fxi -= fn * nx
                fyi -= fn * ny
                if wedge:
                    fni += fn
                if mu_pw > 0.0:
                    wn_xi[i, s] = xi
                    fxi -= ft * ny
                    fyi += ft * nx
                    ti += d * ft
                if rolling is not None:
                    ti += m_r
        buf[i, 0] += fxi
        buf[i, 1] += fyi
        buf[i, 2] += ti
        if wedge:
            buf[i, 3] += fni
    worst[c, W_RATIO] = deepest[0]
    worst[c, W_PART] = deepest[1]
    worst[c, W_X] = deepest[2]
    worst[c, W_Y] = deepest[3]
    worst[c, W_DEEP] = n_deep
    worst[c, W_BAD] = bad
    worst[c, W_BAD_KIND] = bad_kind
    ftouch[c, 0] = t_lo
    ftouch[c, 1] = t_hi


@njit(cache=True)
def _chunk_reduce(c, alive, fbuf, ftouch, force, torque, pos, vel, omega, mass, inv_mass,
                  inv_inertia, pos_ref, half_skin, prm, plates, v2lim, rotate, step_on):
    """Chunk c's share of the reduction (see ``compute_forces``): its particles' forces summed
    over the chunks' buffers (zeroed again), and with ``step_on`` the step closed and the next
    opened for them. Returns (the first particle whose closing velocity is unhealthy: -1, i
    running away, -2 - i non-finite; the largest displacement excess, > 0: rebuild)."""
    nchunk = fbuf.shape[0]
    n = alive.size
    dt = prm[DT]
    wedge = plates is not None and fbuf.shape[2] > 3
    gx, gy, drag, half_dt = prm[GX], prm[GY], prm[DRAG], 0.5 * dt
    lo, hi = _chunk(c, nchunk, n)
    m = -np.inf
    first = -1
    if hi <= lo:
        return first, m
    # The buffers whose touched range meets this chunk's particles (alive is ascending): with
    # the fill's row-wise numbering its own and the one below, so each particle tests about two
    # ranges, not nchunk. Any between that miss are still tested: the sum's order is unchanged.
    b_lo, b_hi = nchunk, 0
    for bs in range(nchunk):
        if ftouch[bs, 0] <= alive[hi - 1] and ftouch[bs, 1] >= alive[lo]:
            b_lo, b_hi = min(b_lo, bs), bs + 1
    for k in range(lo, hi):
        i_s = alive[k]
        i = np.uint64(i_s)  # (unsigned to index, as above)
        fx = fy = tq = f_contacts = 0.0
        for bs in range(b_lo, b_hi):  # in a fixed order; untouched buffers hold zeros
            b = np.uint64(bs)
            if ftouch[b, 0] <= i_s <= ftouch[b, 1]:
                fx += fbuf[b, i, 0]
                fy += fbuf[b, i, 1]
                tq += fbuf[b, i, 2]
                fbuf[b, i, 0] = 0.0
                fbuf[b, i, 1] = 0.0
                fbuf[b, i, 2] = 0.0
                if wedge:
                    f_contacts += fbuf[b, i, 3]
                    fbuf[b, i, 3] = 0.0
        if plates is not None:
            fpx, fpy = _plate_force(i, vel[i, 0], vel[i, 1], mass[i], f_contacts, dt, plates[0],
                                    plates[1], plates[2])
            fx += fpx
            fy += fpy
        force[i, 0] = fx
        force[i, 1] = fy
        torque[i] = tq
        if step_on:
            im, ii = inv_mass[i], inv_inertia[i]
            vx, vy, w = _kicked(vel[i, 0], vel[i, 1], omega[i], fx, fy, tq, im, ii, half_dt,
                                gx, gy, drag, rotate)
            v2 = vx * vx + vy * vy
            if not v2 <= v2lim and first == -1:  # NaN fails the comparison too
                first = i_s if math.isfinite(v2) else -2 - i_s
            vx, vy, w = _kicked(vx, vy, w, fx, fy, tq, im, ii, half_dt, gx, gy, drag, rotate)
            x, y, excess = _drifted(pos[i, 0], pos[i, 1], vx, vy, pos_ref[i, 0], pos_ref[i, 1],
                                    half_skin[i], dt)
            vel[i, 0], vel[i, 1], omega[i] = vx, vy, w
            pos[i, 0], pos[i, 1] = x, y
            m = max(m, excess)
    return first, m


@njit(cache=True, parallel=True)
def compute_forces(pos, vel, omega, radius, mass, alive, nb_start, nb_j, nb_xi, nb_pl, nb_geo,
                   walls, corners, wn_idx, wn_xi, wn_pl, fbuf, ftouch, force, torque, prm, iprm,
                   worst, disks, rolling, plates, plastic, restitution, constant_kt, inv_mass,
                   inv_inertia, pos_ref, half_skin, v2lim, rotate, bad_end, disp, step_on):
    """Contact forces and torques of all alive particles; per-chunk overlap diagnostics in worst.

    Chunk c accumulates into fbuf[c] and records in ftouch[c] the range of particle indices it
    wrote. The reduction reads (and zeroes again) only those ranges: with the fill's row-wise
    numbering a chunk's partners are its own particles' neighbours in index, so the cost of the
    fixed work split does not grow with the number of chunks. Every buffer is zero between calls.
    ``nb_pl``/``wn_pl`` are the contacts' history rows (plastic state, rolling torque).

    ``disks``, ``rolling`` and ``plates`` are None where the scene does not use that sub-model
    (else a small array, the plates' a tuple of arrays: see ``Engine``), and so are ``plastic``, ``restitution`` (neither: the
    elastic law) and ``constant_kt`` (None: Mindlin's k_t): numba compiles a version per
    combination with the unused ones pruned, so the thesis' spheres pay nothing for them.

    The plates' friction is applied in the reduction, where each particle's forces are whole:
    its load may include a share of the normal contact forces on it (``plates[0][PL_WEDGE]``
    > 0, the wedge), which chunks then add up in a fourth buffer column (``fbuf`` has one only
    then). Its spring (``plates[1]``, one row per particle) advances there, once a step.

    With ``step_on`` (velocity Verlet within a call, see ``advance``) the reduction, where each
    particle's force is whole, also closes this step and opens the next for it: the arithmetic
    of ``_kick`` then ``_kick_drift``, with the closing velocity's health check into bad_end
    (-1, or the first particle non-finite: -2 - i, or running away: i) and the displacement
    check into disp; one pass over the particles fewer per step. Unless a contact went bad,
    which leaves the state at the forces.
    """
    nchunk = fbuf.shape[0]
    # Numba gives each thread a run of neighbouring iterations: the chunks' boundaries between
    # threads are as few as the team's (team.blocks), and the rebuild's halves are the same.
    for c in prange(nchunk):
        _chunk_forces(c, pos, vel, omega, radius, mass, alive, nb_start, nb_j,
                      nb_xi, nb_pl, nb_geo, walls, corners, wn_idx, wn_xi, wn_pl, fbuf, ftouch, prm,
                      iprm, worst, disks, rolling, plates, plastic, restitution, constant_kt)
    # (bad_end and disp are arguments of their own: numba's parallel loops lose writes to
    # arrays unpacked from a tuple argument)
    if _first_bad(worst) >= 0:  # a bad contact ends the call at these forces: no step on them
        step_on = False
    for c in prange(nchunk):
        first, m = _chunk_reduce(c, alive, fbuf, ftouch, force, torque, pos, vel, omega, mass,
                                 inv_mass, inv_inertia, pos_ref, half_skin, prm, plates, v2lim,
                                 rotate, step_on)
        if step_on:
            bad_end[c] = first
            disp[c] = m


@njit(cache=True, inline="always")
def _plate_force(i, vx, vy, m, f_contacts, dt, prm, xi, k_coef):
    """Face friction of particle i (``plates`` = (prm, xi, k_coef), see ``Engine``): a spring
    xi[i] per particle for both faces, capped at mu_p N (``plate_spring_force``), advanced by
    the velocity of this force pass times dt (0 where the call does not advance: the force at
    the spring as it stands). The load N = prm[PL_LOAD] m (a share of the weight) +
    prm[PL_WEDGE] f_contacts (a share of the normal contact forces); the spring's stiffness
    is Mindlin's of the two faces' Hertz contacts under N / 2 each, k_p = k_coef[i, 0] N^(1/3),
    and its dashpot c_p = prm[PL_DAMPING] sqrt(m k_p). Without a wedge N is the particle's
    own constant share of its weight, and k_p, c_p are read from k_coef[i, 1:3], worked out
    once (``Engine._set_params``): no power and no root per step. Unloaded, the spring is
    forgotten."""
    if prm[PL_WEDGE] > 0.0:
        load = prm[PL_LOAD] * m + prm[PL_WEDGE] * f_contacts
        if not load > 0.0:
            xi[i, 0] = 0.0
            xi[i, 1] = 0.0
            return 0.0, 0.0
        kp = k_coef[i, 0] * load ** (1.0 / 3.0)
        cp = prm[PL_DAMPING] * math.sqrt(m * kp)
    else:
        load = prm[PL_LOAD] * m
        kp, cp = k_coef[i, 1], k_coef[i, 2]
    fx, fy, xi[i, 0], xi[i, 1] = plate_spring_force(xi[i, 0], xi[i, 1], vx, vy, dt, kp, cp,
                                                    prm[PL_MU] * load)
    return fx, fy


@njit(cache=True, inline="always")
def _kicked(vx, vy, w, fx, fy, tq, inv_m, inv_i, h, gx, gy, drag, rotate):
    """One particle's (vx, vy, omega) after v += h a. Scalars in and out: inlined into a loop,
    a helper that takes the arrays makes numba count references to each of them at every
    particle (a pass over the particles ran five times slower so)."""
    # drag: background viscosity used only to settle a fill (0 during measurements)
    vx = vx + h * (fx * inv_m + gx - drag * vx)
    vy = vy + h * (fy * inv_m + gy - drag * vy)
    if rotate:
        w = w + h * tq * inv_i
    return vx, vy, w


@njit(cache=True, inline="always")
def _drifted(x, y, vx, vy, x_ref, y_ref, half_skin, dt):
    """One particle's (x, y) after x += dt v, and its squared displacement since the last
    rebuild (from ``x_ref``, ``y_ref``) less its squared half skin (> 0: rebuild the lists)."""
    x = x + dt * vx
    y = y + dt * vy
    ddx = x - x_ref
    ddy = y - y_ref
    return x, y, ddx * ddx + ddy * ddy - half_skin * half_skin


# The passes below run outside the force reduction: with velocity Verlet only at a call's first
# and last step (the reduction does every other step's), each worker of the team over its own
# chunks; with the other integrators at every step, serial (a pass over 8000 particles takes
# 35-55 us, and each parallel function costs about 2 s of compile per fresh cache).
@njit(cache=True, inline="always")
def _chunk_kick(c, vel, omega, force, torque, inv_mass, inv_inertia, alive, prm, h, nchunk, rotate):
    """v += h a for chunk c's alive particles; returns the largest v^2 after it (NaN or inf if
    any is not finite), so that the step's health check costs no pass of its own."""
    gx, gy, drag = prm[GX], prm[GY], prm[DRAG]
    lo, hi = _chunk(c, nchunk, alive.size)
    m = 0.0
    for k in range(lo, hi):
        i = alive[k]
        vx, vy, w = _kicked(vel[i, 0], vel[i, 1], omega[i], force[i, 0], force[i, 1],
                            torque[i], inv_mass[i], inv_inertia[i], h, gx, gy, drag, rotate)
        vel[i, 0], vel[i, 1], omega[i] = vx, vy, w
        v2 = vx * vx + vy * vy
        if v2 > m or v2 != v2:
            m = v2
    return m


@njit(cache=True)
def _kick(vel, omega, force, torque, inv_mass, inv_inertia, alive, prm, h, nchunk, rotate, vmax2):
    """``_chunk_kick`` of every chunk, vmax2[c] = its largest v^2."""
    for c in range(nchunk):
        vmax2[c] = _chunk_kick(c, vel, omega, force, torque, inv_mass, inv_inertia, alive, prm, h,
                               nchunk, rotate)


@njit(cache=True, inline="always")
def _chunk_kick_drift(c, pos, vel, omega, force, torque, inv_mass, inv_inertia, pos_ref, half_skin,
                      alive, prm, h, dt, nchunk, rotate):
    """The first half of a Verlet step for chunk c in one pass: v += h a, then x += dt v;
    returns the largest squared displacement since the last rebuild less the squared half
    skin among its particles (> 0: one has moved farther than its half skin)."""
    gx, gy, drag = prm[GX], prm[GY], prm[DRAG]
    lo, hi = _chunk(c, nchunk, alive.size)
    m = -np.inf
    for k in range(lo, hi):
        i = alive[k]
        vx, vy, w = _kicked(vel[i, 0], vel[i, 1], omega[i], force[i, 0], force[i, 1],
                            torque[i], inv_mass[i], inv_inertia[i], h, gx, gy, drag, rotate)
        x, y, excess = _drifted(pos[i, 0], pos[i, 1], vx, vy, pos_ref[i, 0], pos_ref[i, 1],
                                half_skin[i], dt)
        vel[i, 0], vel[i, 1], omega[i] = vx, vy, w
        pos[i, 0], pos[i, 1] = x, y
        m = max(m, excess)
    return m


@njit(cache=True)
def _kick_drift(pos, vel, omega, force, torque, inv_mass, inv_inertia, pos_ref, half_skin, alive,
                prm, h, dt, nchunk, rotate, disp):
    """``_chunk_kick_drift`` of every chunk, disp[c] = its displacement excess."""
    for c in range(nchunk):
        disp[c] = _chunk_kick_drift(c, pos, vel, omega, force, torque, inv_mass, inv_inertia,
                                    pos_ref, half_skin, alive, prm, h, dt, nchunk, rotate)


@njit(cache=True)
def _drift(pos, vel, pos_ref, half_skin, alive, dt, nchunk, disp):
    """x += dt v; disp as in ``_kick_drift``."""
    n = alive.size
    for c in range(nchunk):
        lo, hi = _chunk(c, nchunk, n)
        m = -np.inf
        for k in range(lo, hi):
            i = alive[k]
            x, y, excess = _drifted(pos[i, 0], pos[i, 1], vel[i, 0], vel[i, 1], pos_ref[i, 0],
                                    pos_ref[i, 1], half_skin[i], dt)
            pos[i, 0], pos[i, 1] = x, y
            m = max(m, excess)
        disp[c] = m


@njit(cache=True)
def _kick_change(vel, omega, force, torque, force_old, torque_old, inv_mass, inv_inertia, alive, h,
                 nchunk, rotate):
    """v += h (a_new - a_old): turns a predicted velocity into the Verlet one (gravity cancels)."""
    n = alive.size
    for c in range(nchunk):
        lo, hi = _chunk(c, nchunk, n)
        for k in range(lo, hi):
            i = alive[k]
            vel[i, 0] += h * (force[i, 0] - force_old[i, 0]) * inv_mass[i]
            vel[i, 1] += h * (force[i, 1] - force_old[i, 1]) * inv_mass[i]
            if rotate:
                omega[i] += h * (torque[i] - torque_old[i]) * inv_inertia[i]


@njit(cache=True)
def _health(vel, alive, v_limit):
    """First alive particle with a non-finite or runaway velocity: (status, particle)."""
    v2lim = v_limit * v_limit
    for k in range(alive.size):
        i = alive[k]
        v2 = vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1]
        if not math.isfinite(v2):
            return NON_FINITE, i
        if v2 > v2lim:
            return RUNAWAY, i
    return OK, -1


@njit(cache=True)
def advance(pos, vel, omega, force, torque, radius, mass, inv_mass, inv_inertia, alive, pos_ref,
            half_skin, nb_start, nb_j, nb_xi, nb_pl, nb_geo, walls, corners, wn_idx, wn_xi, wn_pl,
            fbuf, ftouch, prm, iprm, nsteps, resume_mid_step, worst, where, disks, rolling, plates,
            plastic, restitution, constant_kt):
    """Advance up to nsteps; returns (steps completed, status, particle, deepest overlap ratio,
    its particle, most contacts deeper than OVERLAP_RECORD at one step, that count at the last).
    ``where`` gets (step within the call, x, y) of the deepest overlap when it is reached.
    A parallel loop per phase: for every integrator, and for velocity Verlet where the team of
    ``advance_team`` could not run.

    The first half of a step is kick + drift; a particle's drift past its half skin (since the
    last rebuild, at ``pos_ref``) returns NEED_REBUILD with the step half done, and the caller
    resumes it (resume_mid_step) after the rebuild. With velocity Verlet a step's closing
    half-kick, its health check and the next step's kick + drift ride on the force reduction
    (``compute_forces`` with ``step_on``); the call's last step closes with a pass of its own, so that
    the velocities are whole-step ones whenever the call returns at a step's end.
    On entry ``force``/``torque`` hold the forces at the current positions.
    """
    nchunk = fbuf.shape[0]
    dt = prm[DT]
    predicted = iprm[INTEGRATOR] == VERLET_PREDICTED
    verlet = iprm[INTEGRATOR] == VERLET or predicted
    rotate = prm[MU_PP] > 0.0 or prm[MU_PW] > 0.0 or iprm[ROLL_COLUMN] >= 0
    disp = np.zeros(nchunk)
    vmax2 = np.zeros(nchunk)
    v2lim = prm[V_LIMIT] * prm[V_LIMIT]
    worst_ratio, worst_part = 0.0, -1
    deep_max, deep = 0, 0
    force_old = np.empty_like(force) if predicted else np.empty((0, 2))
    torque_old = np.empty_like(torque) if predicted else np.empty(0)
    bad_end = np.full(nchunk, -1, np.int64)
    opened = False  # the last force pass closed its step and opened this one
    for s in range(nsteps):
        if not (resume_mid_step and s == 0):
            if opened:
                opened = False
                status, bad = _unhealthy_end(bad_end)
                if status != OK:  # the last step ended unhealthy: it is the one reported
                    return s - 1, status, bad, worst_ratio, worst_part, deep_max, deep
            elif verlet:
                _kick_drift(pos, vel, omega, force, torque, inv_mass, inv_inertia, pos_ref,
                            half_skin, alive, prm, 0.5 * dt, dt, nchunk, rotate, disp)
            else:  # explicit Euler: position and velocity both from the state at step n
                _drift(pos, vel, pos_ref, half_skin, alive, dt, nchunk, disp)
                _kick(vel, omega, force, torque, inv_mass, inv_inertia, alive, prm, dt, nchunk,
                      rotate, vmax2)
            if disp.max() > 0.0:
                return s, NEED_REBUILD, -1, worst_ratio, worst_part, deep_max, deep
        if predicted:
            force_old[:] = force
            torque_old[:] = torque
            _kick(vel, omega, force, torque, inv_mass, inv_inertia, alive, prm, 0.5 * dt, nchunk,
                  rotate, vmax2)
        fused = verlet and not predicted and s < nsteps - 1
        compute_forces(pos, vel, omega, radius, mass, alive, nb_start, nb_j, nb_xi, nb_pl, nb_geo,
                       walls, corners, wn_idx, wn_xi, wn_pl, fbuf, ftouch, force, torque, prm,
                       iprm, worst, disks, rolling, plates, plastic, restitution, constant_kt,
                       inv_mass, inv_inertia, pos_ref, half_skin, v2lim, rotate, bad_end, disp,
                       fused)
        if predicted:
            # v_pred + dt/2 (a_new - a_old) = v(n+1/2) + dt/2 a_new: the step's end velocity
            _kick_change(vel, omega, force, torque, force_old, torque_old, inv_mass, inv_inertia,
                         alive, 0.5 * dt, nchunk, rotate)
        worst_ratio, worst_part, deep = _tally(worst, s, worst_ratio, worst_part, where, True)
        deep_max = max(deep_max, deep)
        c = _first_bad(worst)
        if c >= 0:
            return (s, int(worst[c, W_BAD_KIND]), int(worst[c, W_BAD]), worst_ratio, worst_part,
                    deep_max, deep)
        if fused:
            opened = True
            continue
        if verlet and not predicted:
            _kick(vel, omega, force, torque, inv_mass, inv_inertia, alive, prm, 0.5 * dt,
                  nchunk, rotate, vmax2)
            healthy = _all_below(vmax2, v2lim)
        else:
            healthy = False  # the other integrators end on another update: look at every one
        if not healthy:
            status, bad = _health(vel, alive, prm[V_LIMIT])
            if status != OK:
                return s, status, bad, worst_ratio, worst_part, deep_max, deep
    return nsteps, OK, -1, worst_ratio, worst_part, deep_max, deep


@njit(cache=True)
def advance_team(pos, vel, omega, force, torque, radius, mass, inv_mass, inv_inertia, alive,
                 pos_ref, half_skin, nb_start, nb_j, nb_xi, nb_pl, nb_geo, walls, corners, wn_idx,
                 wn_xi, wn_pl, fbuf, ftouch, prm, iprm, nsteps, resume_mid_step, where, disks,
                 rolling, plates, plastic, restitution, constant_kt, threads, owner, cost):
    """``advance`` for velocity Verlet with the threads kept in one parallel region for the
    whole call (``team``): each worker takes its share of the chunks (chunk c is worker
    owner[c]'s) through every phase of every step and meets the others at a barrier after each
    phase, in place of the two parallel loops a step of ``advance`` starts. The arithmetic of
    each chunk is ``advance``'s, so the result is the same to the last bit whoever takes which
    chunk. Returns ``advance``'s tuple, or status TEAM_GAVE_UP (nothing done) if the workers did
    not all run at once. ``threads``: numba's thread count (``numba.get_num_threads()``, which
    compiled code cannot ask for and still be cached); a worker per thread, up to one per chunk.
    cost[c, 0] gains the time-stamp cycles chunk c's force passes and reductions took (a row of
    eight per chunk: one cache line, so that workers do not write into each other's), by which
    ``team.plan`` shares the chunks out for the next call."""
    nchunk = fbuf.shape[0]
    workers = max(1, min(threads, nchunk))
    # Shared by the workers, so made here: numba's parallel loop would not see writes to
    # arrays made in its own function.
    sync = np.zeros(team.SYNC_SLOTS, np.int64)
    disp = np.zeros(nchunk)
    vmax2 = np.zeros(nchunk)
    bad_end = np.full(nchunk, -1, np.int64)
    # The chunks' diagnostics by the parity of the step: a worker may write the next step's
    # while another still reads this one's (there is no barrier between them).
    worst = np.zeros((2, nchunk, N_WORST))
    out = np.zeros(7)
    out[1] = TEAM_GAVE_UP
    _team_region(workers, sync, pos, vel, omega, force, torque, radius, mass, inv_mass,
                 inv_inertia, alive, pos_ref, half_skin, nb_start, nb_j, nb_xi, nb_pl, nb_geo,
                 walls, corners, wn_idx, wn_xi, wn_pl, fbuf, ftouch, prm, iprm, nsteps,
                 resume_mid_step, worst, where, disks, rolling, plates, plastic, restitution,
                 constant_kt, disp, vmax2, bad_end, out, owner, cost)
    return (int(out[0]), int(out[1]), int(out[2]), out[3], int(out[4]), int(out[5]),
            int(out[6]))


@njit(cache=True, parallel=True)
def _team_region(workers, sync, pos, vel, omega, force, torque, radius, mass, inv_mass,
                 inv_inertia, alive, pos_ref, half_skin, nb_start, nb_j, nb_xi, nb_pl, nb_geo,
                 walls, corners, wn_idx, wn_xi, wn_pl, fbuf, ftouch, prm, iprm, nsteps,
                 resume_mid_step, worst, where, disks, rolling, plates, plastic, restitution,
                 constant_kt, disp, vmax2, bad_end, out, owner, cost):
    """The one parallel region of ``advance_team``: one iteration per worker."""
    for w in prange(workers):
        if team.rendezvous(sync, workers, team.RENDEZVOUS_POLLS):
            _team_worker(w, workers, sync, pos, vel, omega, force, torque, radius, mass, inv_mass,
                         inv_inertia, alive, pos_ref, half_skin, nb_start, nb_j, nb_xi, nb_pl,
                         nb_geo, walls, corners, wn_idx, wn_xi, wn_pl, fbuf, ftouch, prm, iprm,
                         nsteps, resume_mid_step, worst, where, disks, rolling, plates, plastic,
                         restitution, constant_kt, disp, vmax2, bad_end, out, owner, cost)


@njit(cache=True)
def _team_worker(w, workers, sync, pos, vel, omega, force, torque, radius, mass, inv_mass,
                 inv_inertia, alive, pos_ref, half_skin, nb_start, nb_j, nb_xi, nb_pl, nb_geo,
                 walls, corners, wn_idx, wn_xi, wn_pl, fbuf, ftouch, prm, iprm, nsteps,
                 resume_mid_step, worst, where, disks, rolling, plates, plastic, restitution,
                 constant_kt, disp, vmax2, bad_end, out, owner, cost):
    """Worker w of ``advance_team``: the steps of ``advance`` (velocity Verlet) for its chunks.
    Every decision to stop is taken by every worker from the same shared numbers read after
    the same barrier, so all stop at the same step; worker 0 writes the result into ``out``."""
    nchunk = fbuf.shape[0]
    dt = prm[DT]
    rotate = prm[MU_PP] > 0.0 or prm[MU_PW] > 0.0 or iprm[ROLL_COLUMN] >= 0
    v2lim = prm[V_LIMIT] * prm[V_LIMIT]
    passed = 0  # barriers passed
    worst_ratio, worst_part = 0.0, -1
    deep_max, deep = 0, 0
    done, status, bad = nsteps, OK, -1
    opened = False  # the last reduction closed its step and opened this one
    for s in range(nsteps):
        if not (resume_mid_step and s == 0):
            if opened:
                opened = False
                status, bad = _unhealthy_end(bad_end)
                if status != OK:  # the last step ended unhealthy: it is the one reported
                    done = s - 1
                    break
            else:
                for c in range(nchunk):
                    if owner[c] != w:
                        continue
                    disp[c] = _chunk_kick_drift(c, pos, vel, omega, force, torque, inv_mass,
                                                inv_inertia, pos_ref, half_skin, alive, prm,
                                                0.5 * dt, dt, nchunk, rotate)
                passed = team.barrier(sync, workers, passed)
            if disp.max() > 0.0:
                done, status = s, NEED_REBUILD
                break
        fused = s < nsteps - 1
        wst = worst[s & 1]
        for c in range(nchunk):
            if owner[c] != w:
                continue
            t0 = team.cycles()
            _chunk_forces(c, pos, vel, omega, radius, mass, alive, nb_start, nb_j, nb_xi, nb_pl,
                          nb_geo, walls, corners, wn_idx, wn_xi, wn_pl, fbuf, ftouch, prm, iprm,
                          wst, disks, rolling, plates, plastic, restitution, constant_kt)
            cost[c, 0] += team.cycles() - t0
        passed = team.barrier(sync, workers, passed)
        step_on = fused and _first_bad(wst) < 0  # a bad contact: no step on these forces
        for c in range(nchunk):
            if owner[c] != w:
                continue
            t0 = team.cycles()
            first, m = _chunk_reduce(c, alive, fbuf, ftouch, force, torque, pos, vel, omega, mass,
                                     inv_mass, inv_inertia, pos_ref, half_skin, prm, plates, v2lim,
                                     rotate, step_on)
            cost[c, 0] += team.cycles() - t0
            if step_on:
                bad_end[c] = first
                disp[c] = m
        passed = team.barrier(sync, workers, passed)
        worst_ratio, worst_part, deep = _tally(wst, s, worst_ratio, worst_part, where, w == 0)
        deep_max = max(deep_max, deep)
        b = _first_bad(wst)
        if b >= 0:
            done, status, bad = s, int(wst[b, W_BAD_KIND]), int(wst[b, W_BAD])
            break
        if fused:
            opened = True
            continue
        for c in range(nchunk):
            if owner[c] != w:
                continue
            vmax2[c] = _chunk_kick(c, vel, omega, force, torque, inv_mass, inv_inertia, alive, prm,
                                   0.5 * dt, nchunk, rotate)
        passed = team.barrier(sync, workers, passed)
        if not _all_below(vmax2, v2lim):
            status, bad = _health(vel, alive, prm[V_LIMIT])
            if status != OK:
                done = s
                break
            bad = -1
    if w == 0:
        out[0], out[1], out[2], out[3] = done, status, bad, worst_ratio
        out[4], out[5], out[6] = worst_part, deep_max, deep
