"""Engine-level physics: conservation, Coulomb thresholds, lists, validation, blow-up."""

import math

import numpy as np
import pytest

from hopper_sim.contact.laws import PL_K_UNLOAD
from hopper_sim.engine.simulation import ContactModel, Engine, ParameterError, SimulationError, Walls
from hopper_sim.engine import kernel, team
from hopper_sim.engine.neighbors import bulk_reach


def random_gas(n=60, seed=1, box=0.08, speed=0.3):
    rng = np.random.default_rng(seed)
    side = int(math.ceil(math.sqrt(n)))
    g = (np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2)[:n] + 0.5)
    pos = g * box / side + rng.uniform(-1e-4, 1e-4, (n, 2))
    radius = rng.choice([0.00385, 0.00301], n) * 0.95
    vel = rng.normal(0.0, speed, (n, 2))
    return pos, radius, vel


def hertz_energy(eng):
    """Kinetic + elastic Hertz energy (2/5) k_n alpha^(5/2), brute force over all pairs."""
    e = eng.kinetic_energy()
    x, r = eng.pos, eng.radius
    for i in range(eng.n):
        d = np.hypot(*(x[i + 1:] - x[i]).T)
        alpha = r[i + 1:] + r[i] - d
        rs = r[i] * r[i + 1:] / (r[i] + r[i + 1:])
        kn = 4 / 3 * eng.contact.e_star_pp * np.sqrt(rs)
        e += np.sum(np.where(alpha > 0, 0.4 * kn * np.clip(alpha, 0, None) ** 2.5, 0.0))
    return e


def test_energy_conserved_without_dissipation_and_momentum_always():
    pos, radius, vel = random_gas()
    c = ContactModel(model="elastic", damping=0.0, friction=0.0, wall_friction=0.0)
    eng = Engine(pos, radius, c, vel=vel, gravity=(0, 0), threads=1, impact_speed=1.0)
    e0, p0 = hertz_energy(eng), eng.momentum()
    eng.run(4000)
    assert eng.rebuilds > 2  # lists were rebuilt along the way
    assert hertz_energy(eng) == pytest.approx(e0, rel=2e-3)
    np.testing.assert_allclose(eng.momentum(), p0, atol=1e-15)


@pytest.mark.parametrize("model", ["elastic", "plastic"])
def test_momentum_and_angular_momentum_conserved_with_friction(model):
    pos, radius, vel = random_gas(seed=2)
    c = ContactModel(model=model, damping=800.0, yield_force=0.02, friction=0.5)
    eng = Engine(pos, radius, c, vel=vel, omega=np.random.default_rng(3).normal(0, 50, len(radius)),
                 gravity=(0, 0), threads=1)
    p0, l0, k0 = eng.momentum(), eng.angular_momentum(), eng.kinetic_energy()
    eng.run(4000)
    np.testing.assert_allclose(eng.momentum(), p0, atol=1e-14)
    assert eng.angular_momentum() == pytest.approx(l0, abs=1e-12 + 1e-9 * abs(l0))
    assert eng.kinetic_energy() < k0  # dissipative


def incline_engine(theta_deg, mu, lock_rotation):
    """A particle resting on a flat wall with gravity tilted by theta (an incline)."""
    r = 0.003
    g = 9.81
    th = math.radians(theta_deg)
    walls = Walls()
    walls.add("incline", (-1.0, 0.0), (1.0, 0.0), False, False)
    c = ContactModel(model="elastic", damping=200.0, friction=mu, wall_friction=mu)
    m = 4 / 3 * math.pi * r**3 * c.density
    kn = 4 / 3 * c.e_star_pw * math.sqrt(r)
    rest = (m * g * math.cos(th) / kn) ** (2 / 3)
    eng = Engine([[0.0, r - rest]], [r], c, walls=walls, gravity=(g * math.sin(th), -g * math.cos(th)),
                 threads=1)
    if lock_rotation:
        eng.inertia[:] = np.inf
    return eng


@pytest.mark.parametrize("theta", [20.0, 25.0, 30.0])
def test_block_sticks_below_atan_mu_and_slides_above(theta):
    # A particle that cannot rotate is a block: the Coulomb threshold is tan(theta) = mu.
    mu = 0.5  # atan(0.5) = 26.57 deg
    eng = incline_engine(theta, mu, lock_rotation=True)
    eng.run(int(0.05 / eng.dt))
    x0, t0 = eng.pos[0, 0], eng.t
    eng.run(int(0.1 / eng.dt))
    x1, t1 = eng.pos[0, 0], eng.t
    eng.run(int(0.1 / eng.dt))
    x2 = eng.pos[0, 0]
    g, th = 9.81, math.radians(theta)
    if math.tan(th) < mu:
        assert abs(x2 - x0) < 1e-6
    else:
        accel = ((x2 - x1) - (x1 - x0)) / (t1 - t0) ** 2
        assert accel == pytest.approx(g * (math.sin(th) - mu * math.cos(th)), rel=0.02)


@pytest.mark.parametrize("theta", [40.0, 70.0])
def test_free_sphere_rolls_below_atan_three_and_half_mu_and_slips_above(theta):
    # A sphere (I = 2/5 m r^2) rolls without slip while tan(theta) <= (7/2) mu, at (5/7) g sin;
    # above it slides at g (sin - mu cos). With mu = 0.3 the threshold is 46.4 deg.
    mu = 0.3
    eng = incline_engine(theta, mu, lock_rotation=False)
    g, th = 9.81, math.radians(theta)
    eng.run(int(0.02 / eng.dt))
    v0, t0 = eng.vel[0, 0], eng.t
    eng.run(int(0.05 / eng.dt))
    accel = (eng.vel[0, 0] - v0) / (eng.t - t0)
    slip = eng.vel[0, 0] + eng.omega[0] * eng.pos[0, 1]  # arm: centre to contact point
    if math.tan(th) <= 3.5 * mu:
        assert accel == pytest.approx(5 / 7 * g * math.sin(th), rel=0.02)
        assert abs(slip) < 1e-3 * abs(eng.vel[0, 0])
    else:
        assert accel == pytest.approx(g * (math.sin(th) - mu * math.cos(th)), rel=0.02)
        assert slip > 0.1 * eng.vel[0, 0]


def test_history_survives_rebuilds_exactly_once():
    # One particle resting on another on a floor, shoved sideways so that the pair's and the
    # wall's tangential springs load: forcing a rebuild every step must give bit-identical
    # results to never rebuilding (history dropped or duplicated would change them).
    c = ContactModel(model="plastic", yield_force=0.02, friction=0.8, wall_friction=0.8)
    r = 0.003
    walls = Walls()
    walls.add("floor", (-1.0, 0.0), (1.0, 0.0), False, False)
    pos = [[0.0, r - 1e-6], [0.0, 3 * r - 3e-6]]
    vel = [[0.0, 0.0], [0.01, 0.0]]

    def make():
        return Engine(pos, [r, r], c, walls=walls, vel=vel, threads=1, skin=0.5 * r)

    a, b = make(), make()
    for _ in range(300):
        a.run(1)
        b.run(1)
        b.rebuild()
    assert b.rebuilds > 300 > a.rebuilds
    np.testing.assert_array_equal(a.pos, b.pos)
    np.testing.assert_array_equal(a.omega, b.omega)
    xi_a, xi_b = a.tangential_spring(0, 1), b.tangential_spring(0, 1)
    assert xi_a != 0.0 and xi_a == xi_b
    floor = -1 - 0  # wall 0
    assert a.tangential_spring(0, floor) != 0.0 and a.tangential_spring(0, floor) == b.tangential_spring(0, floor)
    # A list with the pair twice would double the force: count the entries.
    assert b.pair_entries() == 1 and b.wall_entries() == 1


@pytest.mark.parametrize("rolling", ["none", "epsd2"])
def test_a_plastic_contact_that_opens_forgets_all_its_history_and_closes_again_as_new(rolling):
    # Two spinning plastic spheres hit hard enough to yield and part: once apart, their list
    # entry's spring and every history column (the rolling torque's too) must be zero, and
    # the same collision run again from the start, the entry carried through, must give the
    # first one's result to the last bit.
    c = ContactModel(model="plastic", yield_force=0.02, friction=0.5, wall_friction=0.0,
                     rolling=rolling, rolling_friction=0.1 if rolling != "none" else 0.0)
    r = 0.003
    pos, vel = np.array([[0.0, 0.0], [2 * r + 1e-5, 0.0]]), np.array([[0.3, 0.05], [-0.3, -0.05]])
    eng = Engine(pos, [r, r], c, gravity=(0, 0), vel=vel, threads=1, skin=4 * r)
    outcomes = []
    for _ in range(2):
        eng.pos[:], eng.vel[:], eng.omega[:] = pos, vel, [30.0, -10.0]
        eng.invalidate()
        row = eng.nb[0][0]
        closed = yielded = False
        for _ in range(2000):
            eng.run(1)
            apart = np.hypot(*(eng.pos[1] - eng.pos[0])) >= 2 * r
            if not apart:
                closed = True
                yielded |= eng.nb[3][row, PL_K_UNLOAD] != 0.0  # set only past yield
            elif closed:
                break
        eng.run(5)
        assert closed and yielded and eng.pair_entries() == 1 and eng.nb[1][row] == 1
        assert eng.tangential_spring(0, 1) == 0.0 and not eng.nb[3][row].any()
        outcomes.append(np.concatenate([eng.pos.ravel(), eng.vel.ravel(), eng.omega]))
    np.testing.assert_array_equal(outcomes[0], outcomes[1])


def test_neighbour_list_forces_equal_brute_force():
    pos, radius, _ = random_gas(n=200, seed=5, box=0.1)
    pos *= 0.93  # compress so that many pairs overlap
    c = ContactModel(model="elastic", friction=0.0, wall_friction=0.0)
    eng = Engine(pos, radius, c, gravity=(0, 0), threads=1)
    eng.compute_forces()
    brute = np.zeros_like(pos)
    for i in range(len(radius)):
        d = pos - pos[i]
        dist = np.hypot(*d.T)
        alpha = radius + radius[i] - dist
        alpha[i] = -1
        rs = radius * radius[i] / (radius + radius[i])
        fn = np.where(alpha > 0, 4 / 3 * c.e_star_pp * np.sqrt(rs) * np.clip(alpha, 0, None) ** 1.5, 0)
        brute[i] = -np.sum((fn / np.where(dist > 0, dist, 1))[:, None] * d, axis=0)
    assert np.count_nonzero(np.hypot(*brute.T)) > 50
    np.testing.assert_allclose(eng.force, brute, rtol=1e-9, atol=1e-12)


def test_every_list_entry_carries_its_own_pairs_geometry_through_rebuilds_and_removals():
    # The force loop reads each pair's r_i / (r_i + r_j) and sqrt(R*) from its list entry. A
    # polydisperse gas that rebuilds many times and loses particles on the way: every entry
    # must hold its own pair's values, bit for bit those worked out from the radii (a merge that
    # carried them from the wrong old entry would give another pair's).
    pos, _, vel = random_gas(n=150, seed=7, speed=0.5)
    radius = np.random.default_rng(7).uniform(0.0022, 0.0030, 150)
    c = ContactModel(model="plastic", yield_force=0.02, friction=0.5, wall_friction=0.3)
    eng = Engine(pos, radius, c, walls=box_walls(0.08), vel=vel, gravity=(0, -9.81), threads=1,
                 skin=0.5 * radius.min())
    for removed in ([3, 40], [11]):
        eng.run(400)
        eng.remove(removed)
    eng.run(400)
    assert eng.rebuilds > 20
    start, partner, geo = eng.nb[0], eng.nb[1], eng.nb[4]
    checked = 0
    for i in eng.alive:
        for e in range(start[i], start[i + 1]):
            j = partner[e]
            share = radius[i] / (radius[i] + radius[j])
            assert geo[e, 0] == share and geo[e, 1] == math.sqrt(radius[j] * share)
            checked += 1
    assert checked == eng.pair_entries() > 100


def test_a_row_longer_than_the_scratch_width_grows_it_and_keeps_every_pair_and_its_history():
    # A large particle (index 0) in a ring of 24 small ones: its row of partners j > 0 is three
    # times the rebuild's starting scratch width of 8. Every pair within reach must be listed
    # once, rows sorted and packed, and a tangential spring loaded before the growth must
    # survive it.
    c = ContactModel(model="elastic", damping=0.0, friction=0.5, wall_friction=0.0)
    big, small, m = 0.02, 0.002, 24
    phi = 2 * np.pi * np.arange(m) / m
    ring = (big + small - 2e-5) * np.c_[np.cos(phi), np.sin(phi)]
    pos = np.vstack([[0.0, 0.0], ring])
    radius = np.r_[big, np.full(m, small)]
    vel = np.zeros_like(pos)
    vel[1] = [0.0, 0.02]  # tangential slip on the pair (0, 1)
    away = pos.copy()
    away[2:] *= 3.0  # the rest of the ring out of reach at first: rows fit the starting width
    eng = Engine(away, radius, c, gravity=(0, 0), vel=vel, threads=1, skin=0.2 * small)
    assert eng._rows[1].size // eng.n == 8
    eng.run(3)  # the contact is still closed
    spring = eng.tangential_spring(0, 1)
    assert spring is not None and spring != 0.0
    eng.pos[2:] = pos[2:]
    eng.invalidate()  # the rebuild that must grow the scratch rows
    width = eng._rows[1].size // eng.n
    assert width >= m
    assert eng.tangential_spring(0, 1) == spring
    eng.rebuild()  # into the other set of buffers, grown too
    assert eng._rows[1].size // eng.n == width and eng.tangential_spring(0, 1) == spring
    d = np.hypot(*(eng.pos[:, None] - eng.pos[None]).transpose(2, 0, 1))
    reach = radius[:, None] + radius[None] + eng.skin
    listed = set()
    for i in range(eng.n):
        row = eng.pair_row(i)
        assert list(row) == sorted(set(row)) and (row > i).all()
        listed |= {(i, int(j)) for j in row}
    start = eng.nb[0]
    assert start[0] == 0 and (np.diff(start) >= 0).all() and eng.pair_entries() == len(listed)
    assert listed == {(i, j) for i in range(eng.n) for j in range(i + 1, eng.n) if d[i, j] < reach[i, j]}
    assert {j for i, j in listed if i == 0} == set(range(1, m + 1))


def test_more_pairs_than_the_lists_room_grows_both_sets_and_keeps_every_pair_and_its_history():
    # 30 particles on a grid, two of them touching with a slip: with a skin of 20 radii every
    # pair is in reach, 435 entries against the lists' starting room of 4 n + 64 = 184. The
    # rebuild must grow the list (both sets, one per rebuild), list every pair once and carry
    # the loaded tangential spring through.
    c = ContactModel(model="elastic", damping=0.0, friction=0.5, wall_friction=0.0)
    r = 0.002
    pos = 2.5 * r * np.array([(x, y) for y in range(5) for x in range(6)], float)
    pos[1] = pos[0] + [2 * r - 1e-5, 0.0]  # touching 0
    vel = np.zeros_like(pos)
    vel[1] = [0.0, 0.02]
    eng = Engine(pos, np.full(30, r), c, gravity=(0, 0), vel=vel, threads=1, skin=0.2 * r)
    assert eng.nb[1].size == 4 * 30 + 64 and eng.pair_entries() < 4 * 30
    eng.run(3)
    spring = eng.tangential_spring(0, 1)
    assert spring is not None and spring != 0.0
    eng.skin = 40 * r
    for _ in range(2):  # the second rebuild writes into the other set, which must grow too
        eng.invalidate()
        assert eng.pair_entries() == 435 <= eng.nb[1].size
        assert eng.tangential_spring(0, 1) == spring
    assert {(i, int(j)) for i in range(30) for j in eng.pair_row(i)} == \
        {(i, j) for i in range(30) for j in range(i + 1, 30)}
    eng.remove([0])  # its row stays until the next rebuild, but no longer counts
    assert eng.pair_entries() == 435 - 29


def test_a_row_filled_to_the_lists_width_exactly_keeps_its_last_partner():
    # Index 0 has exactly 8 partners in reach (the lists' starting width) and many candidates
    # out of reach scanned after them: none may take the last partner's slot.
    c = ContactModel(model="elastic", damping=0.0, friction=0.0, wall_friction=0.0)
    big, small = 0.02, 0.002
    phi = 2 * np.pi * np.arange(8) / 8
    ring = (big + small + 1e-4) * np.c_[np.cos(phi), np.sin(phi)]
    far = (big + 4 * small) * np.c_[np.cos(phi + 0.2), np.sin(phi + 0.2)]
    farther = (big + 7 * small) * np.c_[np.cos(phi + 0.3), np.sin(phi + 0.3)]
    pos = np.vstack([[0.0, 0.0], ring, far, farther])
    radius = np.r_[big, np.full(24, small)]
    eng = Engine(pos, radius, c, gravity=(0, 0), threads=1, skin=0.5 * small)
    assert eng._rows[1].size // eng.n == 8
    assert list(eng.pair_row(0)) == list(range(1, 9))


def test_cells_sized_by_the_bulk_still_list_every_pair_of_the_few_fast_particles():
    # 900 particles, 8 of them fast: their skins, grown with their speed, reach past half a cell
    # sized by the bulk's reach, so their pairs of a longer cut come from the wider search of
    # the few (_add_far_pairs), the rest from the cells. The lists must hold exactly the pairs
    # closer than reach_i + reach_j, in sorted rows, and a run must be bit for bit the run with
    # one skin for all.
    pos, radius, vel = random_gas(n=900, seed=11, box=0.26, speed=0.02)
    vel[::120] *= 40.0  # 8 of them: under the hundredth that the cells leave out
    c = ContactModel(model="plastic", yield_force=0.2, friction=0.5, wall_friction=0.3)
    runs = {}
    for horizon in (0, 40):
        runs[horizon] = Engine(pos, radius, c, walls=box_walls(0.26), vel=vel, gravity=(0, -9.81),
                               threads=1, skin=0.1 * radius.min(), skin_horizon=horizon)
    b = runs[40]
    reach = radius + b.half_skin
    cell = 2.0 * bulk_reach(reach, b.alive)
    assert cell < 2.0 * reach.max()
    d = np.hypot(*(b.pos[:, None] - b.pos[None]).transpose(2, 0, 1))
    listed = set()
    for i in range(b.n):
        row = b.pair_row(i)
        assert list(row) == sorted(set(row)) and (row > i).all()
        listed |= {(i, int(j)) for j in row}
    assert listed == {(i, j) for i in range(b.n) for j in range(i + 1, b.n)
                      if d[i, j] < reach[i] + reach[j]}
    far = [(i, j) for i, j in listed if reach[i] + reach[j] > cell]
    assert len(far) >= 8, len(far)
    for eng in runs.values():
        eng.run(300)
    for name in ("pos", "vel", "omega"):
        np.testing.assert_array_equal(getattr(runs[0], name), getattr(runs[40], name))


def test_threads_and_repeats_do_not_change_the_result_for_a_fixed_chunk_count():
    # 1 against 2 threads (the most this machine's numba allows), and 2 threads run twice: the
    # same chunks give bit-identical results whatever the thread count and the scheduling.
    pos, radius, vel = random_gas(seed=7)
    c = ContactModel(model="plastic", yield_force=0.02, friction=0.5)
    runs = {}
    for threads in (1, 2, 2):
        eng = Engine(pos, radius, c, vel=vel, gravity=(0, -9.81), threads=threads, chunks=4)
        eng.run(500)
        runs.setdefault(threads, []).append(np.concatenate([eng.pos.ravel(), eng.vel.ravel(), eng.omega]))
    np.testing.assert_array_equal(runs[1][0], runs[2][0])
    np.testing.assert_array_equal(runs[2][0], runs[2][1])



@pytest.mark.parametrize("numbering", ["rows", "scrambled"])
def test_the_reduction_sums_every_chunks_buffer_that_holds_a_share_of_a_particles_force(numbering):
    # Each chunk writes its pairs' forces into a buffer of its own and the reduction reads, for
    # a chunk's particles, only the buffers whose touched range meets them. Against one chunk
    # (one buffer, nothing to skip) eight chunks give the same forces to round-off: the order
    # of the sums differs, a skipped share would be a whole contact's force. Rows: the numbering
    # a fill has (a chunk meets its own buffer and the one below); scrambled: every buffer.
    pos, radius, vel = random_gas(n=200, seed=11, box=0.1)  # most larger pairs touch
    if numbering == "scrambled":
        order = np.random.default_rng(2).permutation(pos.shape[0])
        pos, radius, vel = pos[order], radius[order], vel[order]
    c = ContactModel(model="plastic", yield_force=0.02, friction=0.5, wall_friction=0.4)
    engines = {}
    for chunks in (1, 8):
        eng = Engine(pos, radius, c, walls=box_walls(0.1), vel=vel, gravity=(0, -9.81), threads=1,
                     chunks=chunks)
        eng.omega[:] = np.random.default_rng(3).normal(0.0, 20.0, pos.shape[0])
        eng.compute_forces()
        engines[chunks] = eng
    one, eight = engines[1], engines[8]
    touched = eight.ftouch
    assert np.all(touched[:, 1] >= touched[:, 0])
    if numbering == "rows":  # the case the window is for: some buffers meet only their neighbours
        assert touched[0, 1] < touched[-1, 0]
    closed = np.abs(one.force).sum(axis=1) > 0
    assert closed.sum() > 100
    np.testing.assert_allclose(eight.force, one.force, rtol=1e-12, atol=1e-12 * np.abs(one.force).max())
    np.testing.assert_allclose(eight.torque, one.torque, rtol=1e-12, atol=1e-12 * np.abs(one.torque).max())


def test_any_share_of_the_chunks_among_the_workers_gives_the_same_bits(monkeypatch):
    # The team re-shares the chunks by their measured costs as it goes; which worker takes a
    # chunk must change no bit. Shares forced in turn, lopsided ones too, against one thread.
    pos, radius, vel = random_gas(seed=7)
    c = ContactModel(model="plastic", yield_force=0.02, friction=0.5, wall_friction=0.4)
    make = lambda threads: Engine(pos, radius, c, walls=box_walls(0.08), vel=vel,
                                  gravity=(0, -9.81), threads=threads, chunks=4)
    reference = make(1).run(1200)
    shares = [np.array(s, np.int64) for s in ([0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 1, 0], [1, 1, 0, 1])]
    calls = []
    def forced(cost, owner, workers):
        assert workers == 2 and cost.shape == (4,) and (cost > 0).all()
        calls.append(1)
        return shares[len(calls) % len(shares)]
    monkeypatch.setattr(team, "plan", forced)
    monkeypatch.setattr(team, "PLAN_STEPS", 16)  # a new share every 16 steps, not every 200
    eng = make(2).run(1200)
    assert len(calls) > 20 and eng.team
    for name in ("pos", "vel", "omega"):
        np.testing.assert_array_equal(getattr(eng, name), getattr(reference, name))


def test_the_chunks_are_shared_out_in_runs_of_neighbours_by_their_costs():
    # The fill's chunk costs at t = 0.6 s (force pass, us): the even runs {0, 1} against {2, 3}
    # are 2.16 to one; the best runs, {0} against {1, 2, 3}, 1.56 to one.
    cost = np.array([157.6, 118.4, 88.5, 39.2])
    halves = team.blocks(4, 2)
    np.testing.assert_array_equal(halves, [0, 0, 1, 1])
    np.testing.assert_array_equal(team.plan(cost, halves, 2), [0, 1, 1, 1])
    np.testing.assert_array_equal(team.blocks(7, 3), [0, 0, 0, 1, 1, 2, 2])
    np.testing.assert_array_equal(team.blocks(2, 4), [0, 1])  # never more workers than chunks
    # Near balance already: no chunk moves for less than PLAN_GAIN.
    assert team.plan(np.array([100.0, 100.0, 97.5, 100.0]), halves, 2) is halves
    assert team.plan(cost, halves, 1) is halves and team.plan(np.zeros(4), halves, 2) is halves
    # The runs are the best ones (found by trying every set of cuts), each worker one run of
    # at least one chunk, in order.
    import itertools
    rng = np.random.default_rng(0)
    for workers, nchunk in ((2, 4), (2, 7), (3, 6), (3, 8), (4, 4), (5, 16)):
        for _ in range(20):
            cost = rng.lognormal(0.0, 1.0, nchunk)
            share = team.plan(cost, np.zeros(nchunk, np.int64), workers)  # from all on one
            busiest = np.bincount(share, weights=cost, minlength=workers).max()
            best = min(max(cost[i:j].sum() for i, j in zip((0, *cuts), (*cuts, nchunk)))
                       for cuts in itertools.combinations(range(1, nchunk), workers - 1))
            assert busiest == pytest.approx(best, rel=1e-12)
            np.testing.assert_array_equal(np.diff(share) >= 0, True)  # runs, in order
            assert np.unique(share).size == workers

def box_walls(side):
    walls = Walls()
    corners = [(0.0, 0.0), (side, 0.0), (side, side), (0.0, side)]
    for k in range(4):
        walls.add(f"side{k}", corners[k], corners[(k + 1) % 4])
    return walls


def test_a_skin_horizon_gives_each_particle_room_for_its_speed_and_changes_no_result():
    # A boxed gas, a tenth of it fast: each particle's half skin is half the rest skin plus
    # what it covers in `horizon` steps at its speed of the build (at most the smallest
    # diameter). The lists then hold exactly the pairs closer than r_i + r_j + h_i + h_j (walls:
    # r_i + 2 h_i), the fast few stop forcing rebuilds, and the run is bit for bit the run
    # with one skin for all (every contact is listed either way).
    pos, radius, vel = random_gas(n=80, seed=3, speed=0.02)
    vel[::10] *= 40.0
    c = ContactModel(model="plastic", yield_force=0.02, friction=0.5, wall_friction=0.3)
    runs = {}
    for horizon in (0, 30):
        eng = Engine(pos, radius, c, walls=box_walls(0.08), vel=vel, gravity=(0, -9.81), threads=1,
                     skin=0.1 * radius.min(), skin_horizon=horizon)
        eng.run(1500)
        runs[horizon] = eng
    a, b = runs[0], runs[30]
    for name in ("pos", "vel", "omega"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert b.rebuilds < 0.6 * a.rebuilds
    np.testing.assert_array_equal(a.half_skin, 0.05 * radius.min())
    speed = np.hypot(*b.vel.T)
    b.rebuild()
    expect = 0.05 * radius.min() + np.minimum(30 * b.dt * speed, 2 * radius.min())
    np.testing.assert_allclose(b.half_skin, expect, rtol=1e-12)
    assert b.half_skin.max() > 3 * b.half_skin.min()
    reach = radius + b.half_skin
    d = np.hypot(*(b.pos[:, None] - b.pos[None]).transpose(2, 0, 1))
    listed = {(i, int(j)) for i in range(b.n) for j in b.pair_row(i)}
    assert listed == {(i, j) for i in range(b.n) for j in range(i + 1, b.n)
                      if d[i, j] < reach[i] + reach[j]}
    x, y = b.pos.T
    gap = np.stack([y, 0.08 - x, 0.08 - y, x], 1)  # to the four sides, in the order added
    near = gap < (radius + 2 * b.half_skin)[:, None]
    assert b.wall_entries() == np.count_nonzero(near) > 0
    with pytest.raises(ParameterError, match="neighbor.horizon"):
        Engine(pos, radius, c, skin_horizon=-1)


def test_disk_shape_mass_and_inertia():
    c = ContactModel(model="elastic")  # Thornton & Ning's plastic law is for spheres only
    eng = Engine([[0, 0]], [0.004], c, shape="disk", thickness=0.0032, gravity=(0, 0))
    m = math.pi * 0.004**2 * 0.0032 * c.density
    assert eng.mass[0] == pytest.approx(m)
    assert eng.inertia[0] == pytest.approx(0.5 * m * 0.004**2)


@pytest.mark.parametrize("field,value", [
    ("youngs", 0.0), ("youngs", -1.0), ("poisson", 0.6), ("poisson", -1.0), ("friction", -0.1),
    ("wall_friction", -0.1), ("damping", -1.0), ("yield_force", 0.0), ("model", "viscous"),
    ("density", 0.0),
])
def test_bad_contact_parameters_name_the_field(field, value):
    with pytest.raises(ParameterError, match=field):
        Engine([[0, 0]], [0.003], ContactModel(**{field: value}))


def test_bad_engine_parameters_name_the_field():
    with pytest.raises(ParameterError, match="dt"):
        Engine([[0, 0]], [0.003], ContactModel(), dt=0.0)
    with pytest.raises(ParameterError, match="diameter"):
        Engine([[0, 0]], [0.0], ContactModel())


def test_blow_up_names_step_particle_and_safe_dt():
    pos, radius, vel = random_gas(seed=4, speed=5.0)
    c = ContactModel(model="elastic", friction=0.0, wall_friction=0.0)
    with pytest.warns(UserWarning, match="more than twice the automatic"):
        eng = Engine(pos, radius, c, vel=vel, gravity=(0, 0), threads=1, dt=1.1e-4, overlap_check=0.1)
    with pytest.raises(SimulationError, match=r"step \d+.*particle \d+.*safe dt is"):
        eng.run(2000)


def test_a_steps_closing_half_kick_riding_on_the_next_pass_changes_nothing():
    # Within one call each step's closing half-kick shares a pass with the next step's opening
    # one; a call of one step closes it on its own. Both must give the same bits, and a
    # runaway must be caught at the same step and particle.
    pos, radius, vel = random_gas(seed=5)
    c = ContactModel(model="plastic", yield_force=0.02, friction=0.5, wall_friction=0.4)
    make = lambda: Engine(pos, radius, c, walls=box_walls(0.08), vel=vel, gravity=(0, -9.81),
                          threads=1, skin=0.1 * radius.min())
    whole, stepped = make().run(700), make()
    for _ in range(700):
        stepped.run(1)
    assert whole.rebuilds > 10
    for name in ("pos", "vel", "omega"):
        np.testing.assert_array_equal(getattr(whole, name), getattr(stepped, name))
    messages = []
    for steps_per_call in (5000, 1):
        eng = Engine([[0.0, 0.0], [0.1, 0.0]], [0.003, 0.003], c, gravity=(0, -9.81), threads=1,
                     speed_limit=0.5)
        eng.vel[1] = [0.0, 0.2]  # the second particle reaches the limit later
        with pytest.raises(SimulationError, match=r"particle 0 has a runaway speed") as err:
            for _ in range(5000 // steps_per_call):
                eng.run(steps_per_call)
        messages.append(str(err.value))
    assert messages[0] == messages[1]


@pytest.mark.parametrize("threads", [1, 2])
def test_a_team_of_workers_in_one_parallel_region_gives_the_bits_of_a_loop_per_phase(threads):
    # kernel.advance_team (one parallel region a call, the workers meeting at barriers) against
    # kernel.advance (two parallel loops a step): the same chunks and arithmetic, so the same
    # bits through rebuilds (calls that stop mid-step) and removals, and a blow-up reported at
    # the same step and particle.
    pos, radius, vel = random_gas(seed=5)
    c = ContactModel(model="plastic", yield_force=0.02, friction=0.5, wall_friction=0.4)
    states = []
    for use_team in (False, True):
        eng = Engine(pos, radius, c, walls=box_walls(0.08), vel=vel, gravity=(0, -9.81),
                     threads=threads, skin=0.1 * radius.min())
        eng.team = use_team
        for k in range(7):
            eng.run(100)
            if k == 3:
                eng.remove([5, 17])
        assert eng.team == use_team and eng.rebuilds > 10  # the team never gave up
        states.append(np.concatenate([eng.pos.ravel(), eng.vel.ravel(), eng.omega, eng.nb[2]]))
    np.testing.assert_array_equal(states[0], states[1])
    messages = []
    for use_team in (False, True):
        eng = Engine([[0.0, 0.0], [0.1, 0.0]], [0.003, 0.003], c, gravity=(0, -9.81),
                     threads=threads, speed_limit=0.5)
        eng.team = use_team
        eng.vel[1] = [0.0, 0.2]
        with pytest.raises(SimulationError, match=r"particle 0 has a runaway speed") as err:
            eng.run(5000)
        messages.append(str(err.value))
        fast = random_gas(seed=4, speed=5.0)
        with pytest.warns(UserWarning, match="more than twice the automatic"):
            eng = Engine(*fast[:2], ContactModel(model="elastic", friction=0.0, wall_friction=0.0),
                         vel=fast[2], gravity=(0, 0), threads=threads, dt=1.1e-4,
                         overlap_check=0.1)
        eng.team = use_team
        with pytest.raises(SimulationError, match=r"step \d+.*particle \d+") as err:
            eng.run(2000)
        messages.append(str(err.value))
    assert messages[:2] == messages[2:]


def test_a_rendezvous_gives_up_on_a_worker_that_never_comes_and_tells_a_late_one():
    sync = np.zeros(team.SYNC_SLOTS, np.int64)
    assert not team.rendezvous(sync, 2, 50)  # alone of two: the other never arrives
    assert sync[team.RENDEZVOUS] < 0
    assert not team.rendezvous(sync, 2, 50)  # the other, late, finds the team given up
    sync[:] = 0
    sync[team.RENDEZVOUS] = 1  # the other is there already
    assert team.rendezvous(sync, 2, 50)
    assert team.rendezvous(np.zeros(team.SYNC_SLOTS, np.int64), 1, 0)


def test_an_engine_whose_team_gives_up_goes_on_with_a_loop_per_phase(monkeypatch):
    # A threading layer that runs two workers' iterations in turn would leave the first
    # waiting: the kernel then returns TEAM_GAVE_UP having done nothing, and the engine runs
    # that call and the rest with kernel.advance, to the same bits.
    pos, radius, vel = random_gas(seed=3)
    c = ContactModel(model="plastic", yield_force=0.02, friction=0.5)
    make = lambda: Engine(pos, radius, c, walls=box_walls(0.08), vel=vel, gravity=(0, -9.81),
                          threads=1)
    reference = make()
    reference.team = False
    reference.run(300)
    calls = []
    def gives_up(*args):
        calls.append(1)
        return 0, kernel.TEAM_GAVE_UP, -1, 0.0, -1, 0, 0
    monkeypatch.setattr(kernel, "advance_team", gives_up)
    eng = make()
    eng.run(300)
    assert len(calls) == 1 and not eng.team
    np.testing.assert_array_equal(eng.pos, reference.pos)
    np.testing.assert_array_equal(eng.vel, reference.vel)


def test_user_dt_above_the_stability_limit_is_refused_before_running():
    with pytest.raises(ParameterError, match=r"dt = 0.001 s is above the stability limit .* allowed: dt <="):
        Engine([[0, 0]], [0.003], ContactModel(), dt=1e-3)


# Renumbering by place --------------------------------------------------------------------------
@pytest.mark.parametrize("curve", ["rows", "hilbert"])
def test_both_walks_visit_every_cell_once_each_next_to_the_last(curve):
    from hopper_sim.engine.ordering import ORDERS
    for bits in (1, 2, 5):
        side = 1 << bits
        ix, iy = (a.ravel() for a in np.meshgrid(np.arange(side), np.arange(side), indexing="ij"))
        keys = ORDERS[curve](ix, iy)
        assert sorted(keys.tolist()) == list(range(side * side))
        walk = np.argsort(keys)
        assert np.all(np.abs(np.diff(ix[walk])) + np.abs(np.diff(iy[walk])) == 1)
    if curve == "rows":
        assert np.all(np.diff(iy[walk]) >= 0)  # from the bottom up


def pairs_by_particle(eng):
    """{(p, q): (xi, history...)} of every pair in the lists, by the particles' own index p < q,
    the rolling torque as the one on p: what must survive a renumbering bit for bit."""
    roll = eng.contact.rolling_column
    out = {}
    for i in range(eng.n):
        for e in range(eng.nb[0][i], eng.nb[0][i + 1]):
            j = eng.nb[1][e]
            p, q = eng.ids[i], eng.ids[j]
            hist = eng.nb[3][e].copy() if eng.nb[3].shape[0] else np.zeros(0)
            if p > q and roll >= 0:
                hist[roll] = -hist[roll]
            out[min(p, q), max(p, q)] = (eng.nb[2][e], *hist.tolist())
    return out


def wall_contacts_by_particle(eng):
    """{(p, wall): (xi, history...)} of the wall contacts with history, by particle."""
    out = {}
    for i in range(eng.n):
        for s in np.flatnonzero(eng.wn[0][i] >= 0):
            hist = (eng.wn[1][i, s], *eng.wn[2][i, s].tolist())
            if any(h != 0.0 for h in hist):
                out[int(eng.ids[i]), int(eng.wn[0][i, s])] = hist
    return out


def mixed_box(sort_every=0, threads=1, skin=None, seed=13, sort_order="rows"):
    """A boxed gas under gravity whose numbering says nothing of where the particles are, with
    friction, rolling resistance and the plastic law (every kind of contact history)."""
    pos, radius, vel = random_gas(n=150, seed=seed, box=0.1, speed=0.2)
    order = np.random.default_rng(seed).permutation(pos.shape[0])
    c = ContactModel(model="plastic", yield_force=0.02, friction=0.5, wall_friction=0.4,
                     rolling="epsd2", rolling_friction=0.1)
    eng = Engine(pos[order], radius[order], c, walls=box_walls(0.1), vel=vel[order],
                 gravity=(0, -9.81), threads=threads, skin=skin, sort_every=sort_every,
                 sort_order=sort_order)
    eng.omega[:] = np.random.default_rng(seed + 1).normal(0.0, 20.0, pos.shape[0])
    return eng


def chunk_crossings(eng):
    """The share of the alive particles' pair entries whose two particles are in different chunks."""
    chunk_of = np.full(eng.n, -1)
    for c in range(eng.chunks):
        lo, hi = kernel._chunk(c, eng.chunks, eng.alive.size)
        chunk_of[eng.alive[lo:hi]] = c
    cross = total = 0
    for i in eng.alive:
        row = eng.pair_row(i)
        total += row.size
        cross += np.count_nonzero(chunk_of[row] != chunk_of[i])
    return cross / max(total, 1)


@pytest.mark.parametrize("curve", ["rows", "hilbert"])
def test_renumbering_keeps_every_contact_its_history_and_each_particles_force(curve):
    a, b = mixed_box(sort_order=curve), mixed_box(sort_order=curve)
    a.run(3000)  # most of the gas down on the floor
    b.run(3000)
    before, crossing_before = pairs_by_particle(b), chunk_crossings(b)
    springs = sum(1 for v in before.values() if v[0] != 0.0)
    rolling = sum(1 for v in before.values() if v[-1] != 0.0)
    assert springs > 20 and rolling > 20 and b.wall_entries() > 5
    walls_before = wall_contacts_by_particle(b)
    assert len(walls_before) > 5
    b._permute(np.arange(b.n)[::-1])  # a swap of every pair's order, the lists as they stand
    assert pairs_by_particle(b) == before
    b.renumber()
    assert not np.array_equal(b.ids, np.arange(b.n))
    # the rebuild lists the pairs in reach now, not at the last build: every contact among them
    loaded = lambda pairs: {k: v for k, v in pairs.items() if any(h != 0.0 for h in v)}
    assert loaded(pairs_by_particle(b)) == loaded(before)
    assert wall_contacts_by_particle(b) == walls_before
    assert chunk_crossings(b) < 0.5 * crossing_before
    for name in ("pos", "vel", "omega", "radius", "mass", "inertia", "plate_xi", "half_skin"):
        np.testing.assert_array_equal(b.by_id(getattr(b, name)), getattr(a, name))
    a.compute_forces()
    b.compute_forces()
    scale = np.abs(a.force).max()
    np.testing.assert_allclose(b.by_id(b.force), a.force, rtol=1e-12, atol=1e-12 * scale)
    np.testing.assert_allclose(b.by_id(b.torque), a.torque, rtol=1e-12,
                               atol=1e-12 * np.abs(a.torque).max())
    # and on from there: the same flow to the round-off of the sums' order
    a.run(200)
    b.run(200)
    np.testing.assert_allclose(b.by_id(b.pos), a.pos, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(b.slots(b.ids), np.arange(b.n))


def test_renumbering_every_so_many_steps_is_the_same_at_any_thread_count_and_skin():
    runs = {}
    for threads, skin in ((1, None), (2, None), (1, 0.001)):
        eng = mixed_box(sort_every=150, threads=threads, skin=skin)
        eng.run(400)
        eng.run(300)  # a call that begins between two renumberings
        runs[threads, skin] = eng
    ref = runs[1, None]
    assert ref._sorted_at == 600 and not np.array_equal(ref.ids, np.arange(ref.n))
    assert runs[1, 0.001].rebuilds != ref.rebuilds
    for eng in runs.values():
        np.testing.assert_array_equal(eng.ids, ref.ids)
        for name in ("pos", "vel", "omega"):
            np.testing.assert_array_equal(getattr(eng, name), getattr(ref, name))
    with pytest.raises(ParameterError, match="neighbor.sort_every"):
        mixed_box(sort_every=-1)
    with pytest.raises(ParameterError, match="neighbor.sort_every = 2.5"):
        mixed_box(sort_every=2.5)
    with pytest.raises(ParameterError, match="neighbor.sort_order = 'morton'"):
        mixed_box(sort_order="morton")


def test_an_engine_restored_before_a_renumbering_goes_on_to_the_same_bits():
    from hopper_sim.scene import checkpoint
    whole, part = mixed_box(sort_every=150), mixed_box(sort_every=150)
    whole.run(500)
    part.run(320)
    state = checkpoint.engine_state(part)
    assert not np.array_equal(state["ids"], np.arange(part.n))
    fresh = mixed_box(sort_every=150)
    checkpoint.restore_engine(fresh, state)
    fresh.run(180)  # across the renumbering at step 450
    assert fresh._sorted_at == 450
    for name in ("pos", "vel", "omega", "ids", "radius", "mass"):
        np.testing.assert_array_equal(getattr(fresh, name), getattr(whole, name))
    bad = dict(state, ids=np.zeros_like(state["ids"]))
    with pytest.raises(checkpoint.CorruptCheckpoint, match="ids"):
        checkpoint.restore_engine(mixed_box(), bad)
