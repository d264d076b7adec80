"""Jam release (kick, tap, none): the momentum and energy each gives, the energy bound, the
escalation, and what a run records; the release rules on synthetic beds and tiny hoppers."""

import math

import numpy as np
import pytest

from hopper_sim.io.netcdf import read_run, to_dataset, write_atomic
from hopper_sim.io.run_checks import check_run
from hopper_sim.scene import config
from hopper_sim.scene.discharge import run_discharge
from hopper_sim.scene.flow_rules import flat_end_of_flow, flow_exits
from hopper_sim.scene.jam_release import ReleasePolicy

G = 9.81


def policy(kind="tap", **over):
    jam = config.resolve({})["jam"] | {"release": kind} | over
    return ReleasePolicy.from_config(jam, G)


def bed(n=500, speed=0.004, seed=0):
    """A nearly resting bed: masses of the thesis' two sizes, small random velocities."""
    rng = np.random.default_rng(seed)
    radius = np.where(rng.random(n) < 0.38, 0.00385, 0.00301)
    mass = 1190.0 * 4 / 3 * math.pi * radius ** 3
    vel = rng.normal(0.0, speed, (n, 2))
    return vel, mass, radius


def kinetic(vel, mass):
    return 0.5 * float(np.sum(mass * np.sum(vel ** 2, axis=1)))


@pytest.mark.parametrize("angle", [0.0, 30.0, -90.0, 180.0])
def test_tap_gives_every_particle_the_same_pulse(angle):
    vel, mass, radius = bed()
    p = policy(tap_angle=angle, tap_speed=0.05)
    before = vel.copy()
    done = p.apply(vel, mass, 0, np.random.default_rng(1), p.energy_scale(mass, radius))
    dv = vel - before
    a = math.radians(angle)
    np.testing.assert_allclose(dv, np.broadcast_to([0.05 * math.sin(a), 0.05 * math.cos(a)], dv.shape),
                               atol=1e-15)
    # Relative velocities are untouched: a tap moves the bed, it does not stir it.
    np.testing.assert_allclose(np.diff(vel, axis=0), np.diff(before, axis=0), atol=1e-15)
    m = mass.sum()
    np.testing.assert_allclose(done.impulse, [m * 0.05 * math.sin(a), m * 0.05 * math.cos(a)], rtol=1e-12)
    b = float(np.sum(mass * (before @ [math.sin(a), math.cos(a)])))
    assert done.energy == pytest.approx(0.5 * m * 0.05 ** 2 + 0.05 * b, rel=1e-9)
    assert done.energy == pytest.approx(kinetic(vel, mass) - kinetic(before, mass), rel=1e-9)
    assert done.energy_fraction == pytest.approx(done.energy / (m * G * 2 * radius.mean()), rel=1e-12)


def test_kick_gives_random_directions_of_one_speed():
    vel, mass, radius = bed(n=4000, speed=0.0)
    p = policy("kick", kick_speed=0.05)
    done = p.apply(vel, mass, 0, np.random.default_rng(2), p.energy_scale(mass, radius))
    np.testing.assert_allclose(np.hypot(*vel.T), 0.05, rtol=1e-12)
    # From rest every particle gains 1/2 m s^2; the summed impulse is a random walk, ~ sqrt(N) m s.
    assert done.energy == pytest.approx(0.5 * mass.sum() * 0.05 ** 2, rel=1e-12)
    assert np.hypot(*done.impulse) < 5 * math.sqrt(np.sum((mass * 0.05) ** 2) / 2)
    angles = np.arctan2(vel[:, 1], vel[:, 0])
    assert abs(np.mean(np.cos(angles))) < 0.05 and abs(np.mean(np.sin(angles))) < 0.05


@pytest.mark.parametrize("kind", ["tap", "kick"])
def test_the_energy_bound_caps_any_release(kind):
    """A nominal speed far above the bound adds exactly max_energy M g d, on a moving bed too."""
    vel, mass, radius = bed(speed=0.02)
    p = policy(kind, tap_speed=2.0, tap_speed_max=5.0, kick_speed=2.0, kick_speed_max=5.0, max_energy=0.25)
    scale = p.energy_scale(mass, radius)
    before = vel.copy()
    done = p.apply(vel, mass, 0, np.random.default_rng(3), scale)
    assert done.energy_fraction == pytest.approx(0.25, rel=1e-9)
    assert kinetic(vel, mass) - kinetic(before, mass) == pytest.approx(0.25 * scale, rel=1e-9)
    # From rest that is the speed that lifts a free bed by a quarter diameter: s^2 = 2 g (d / 4).
    still = np.zeros_like(vel)
    done = p.apply(still, mass, 0, np.random.default_rng(3), scale)
    assert done.speed == pytest.approx(math.sqrt(2 * G * 0.25 * 2 * radius.mean()), rel=1e-12)


def test_escalation_grows_to_the_cap_and_stays():
    p = policy(tap_speed=0.04, tap_growth=2.0, tap_speed_max=0.2)
    assert [p.nominal_speed(k) for k in range(5)] == pytest.approx([0.04, 0.08, 0.16, 0.2, 0.2])


def test_none_releases_nothing():
    vel, mass, radius = bed(n=10)
    p = policy("none")
    with pytest.raises(ValueError, match="none"):
        p.apply(vel, mass, 0, np.random.default_rng(0), 1.0)


def test_release_keys_are_checked():
    with pytest.raises(config.ParameterError, match=r"jam\.release = 'hammer' is invalid; allowed: 'kick', 'tap', 'none'"):
        config.resolve({"jam": {"release": "hammer"}})
    with pytest.raises(config.ParameterError, match=r"jam\.max_energy = 2 is invalid; allowed: <= 1"):
        config.resolve({"jam": {"max_energy": 2}})
    with pytest.raises(config.ParameterError, match=r"jam\.tap_angle = 200 is invalid; allowed: <= 180"):
        config.resolve({"jam": {"tap_angle": 200}})


# Tiny hoppers -------------------------------------------------------------------------------
BLOCKED = {"container": {"width": 0.10, "height": 0.20}, "hopper": {"angle": 60.0, "opening": 0.005},
           "particles": {"count": 150}, "time": {"max_time": 10.0},
           "jam": {"window": 0.1, "max_failed_kicks": 4, "tap_growth": 2.0, "max_energy": 0.3},
           "output": {"frames_per_second": 0, "force_times": []}}


def blocked(**jam):
    return config.resolve(BLOCKED | {"jam": BLOCKED["jam"] | jam})


@pytest.mark.filterwarnings("ignore:hopper.opening")
def test_taps_escalate_to_the_bound_then_the_run_ends_jammed(tmp_path):
    """An outlet narrower than every particle: no tap can free it. The run taps max_failed_kicks
    times after the jam, each twice as hard up to the energy bound, then ends as a permanent jam."""
    cfg = blocked(release="tap")
    rec = run_discharge(cfg, progress=False)
    assert rec.status == "jammed" and rec.exit_time == []
    assert len(rec.jam_time) == 1 and len(rec.kick_time) == 4
    bound = math.sqrt(2 * G * 0.3 * 2 * rec.radius.mean())  # the speed that adds 0.3 M g d at rest
    nominal = [0.05, 0.1, 0.2, 0.3]
    for s, s_nominal, f in zip(rec.kick_speed, nominal, rec.kick_energy_fraction):
        assert s <= s_nominal * (1 + 1e-12)
        assert f <= 0.3 * (1 + 1e-9)
    assert rec.kick_speed[0] == pytest.approx(0.05) and rec.kick_speed[1] == pytest.approx(0.1)
    assert rec.kick_speed[-1] == pytest.approx(bound, rel=0.05)  # capped by energy, not speed
    assert rec.kick_energy_fraction[-1] == pytest.approx(0.3, rel=1e-9)
    m = rec.mass.sum()
    for (px, py), s in zip(rec.kick_impulse, rec.kick_speed):
        # the default tap is horizontal, towards +x: a blow on the hopper's side
        assert px == pytest.approx(m * s, rel=1e-12) and py == pytest.approx(0.0, abs=1e-12)
    # The file holds what each tap did.
    path = tmp_path / "run.nc"
    write_atomic(to_dataset(rec), path)
    ds = read_run(path)
    check_run(ds, path)
    np.testing.assert_allclose(ds.kick_speed.values, rec.kick_speed)
    np.testing.assert_allclose(ds.kick_impulse.values, rec.kick_impulse)
    np.testing.assert_allclose(ds.kick_energy_fraction.values, rec.kick_energy_fraction)
    assert "tap" in ds.kick_speed.attrs["long_name"]


@pytest.mark.filterwarnings("ignore:hopper.opening")
def test_release_none_ends_the_run_at_its_first_jam():
    rec = run_discharge(blocked(release="none"), progress=False)
    assert rec.status == "jammed" and len(rec.jam_time) == 1 and rec.kick_time == []


def test_a_tap_frees_a_jam_and_the_flow_resumes():
    """60 deg, D = 2.6 d_small: jams that the taps release; every interval restarts at a tap."""
    cfg = config.resolve({"container": {"width": 0.10, "height": 0.20}, "hopper": {"angle": 60.0, "opening": 0.016},
                          "particles": {"count": 150}, "time": {"max_time": 20.0}, "seed": 1,
                          "jam": {"window": 0.1, "release": "tap", "max_failed_kicks": 20},
                          "output": {"frames_per_second": 0, "force_times": []}})
    rec = run_discharge(cfg, progress=False)
    assert rec.jam_time, "this scene must jam"
    assert rec.status == "emptied"
    released = [t for t, r in zip(rec.kick_time, rec.kick_released) if r]
    assert rec.restart_time[1:] == released
    assert max(rec.kick_energy_fraction) <= cfg["jam"]["max_energy"] * (1 + 1e-9)


# The flat-bottom end of flow with releases (synthetic exit sequences) ---------------------------
def test_exits_a_tap_shakes_loose_are_not_flow():
    flow = np.arange(0.01, 10.0 + 1e-9, 0.01)              # the hopper flows until t = 10 s
    taps = np.arange(10.5, 13.0, 0.5)                      # then every tap frees two particles
    shaken = np.sort(np.concatenate([taps + 0.1, taps + 0.2]))
    exits = np.concatenate([flow, shaken])
    assert flat_end_of_flow(exits, taps, 13.0, window=2.0, trickle=2, wake=0.5) == pytest.approx(10.0)
    np.testing.assert_array_equal(flow_exits(exits, taps, 0.5), flow)
    # Were they counted (no wake), the taps alone would keep the flow going for ever.
    assert flat_end_of_flow(exits, taps, 13.0, window=2.0, trickle=2, wake=0.0) is None


def test_a_flow_a_tap_releases_still_counts():
    """A jam at 10 s, released by the tap at 11 s into 1.5 s of flow: the end is its last exit."""
    exits = np.concatenate([np.arange(0.01, 10.0 + 1e-9, 0.01), np.arange(11.01, 12.5 + 1e-9, 0.01)])
    taps = [10.5, 11.0]
    assert flat_end_of_flow(exits, taps, 13.0, window=2.0, trickle=2, wake=0.5) is None
    assert flat_end_of_flow(exits, taps, 14.6, window=2.0, trickle=2, wake=0.5) == pytest.approx(12.5)
    # Exits before any release are flow; exits exactly at a release came before it.
    np.testing.assert_array_equal(flow_exits([0.1, 11.0, 11.2, 11.6], [11.0], 0.5), [0.1, 11.0, 11.6])


# The release study's table (synthetic runs) ------------------------------------------------------
def test_release_table_compares_each_policy_with_the_reference_on_the_same_case():
    import pandas as pd

    from hopper_sim.analysis.release_study import release_label, release_table

    cfg = config.resolve({})
    tap, kick = release_label(cfg), release_label(config.resolve({"jam": {"release": "kick"}}))
    assert tap == "tap 90 deg 0.05 m/s, cap 0.5 MgD" and kick == "kick 0.05 m/s, cap 0.5 MgD"
    rows = []
    for d, base in ((0.029, 60.0), (0.033, 40.0)):
        for name, factor, jams in ((kick, 1.5, 9), (tap, 1.0, 4)):  # the reference listed second
            for k, status in enumerate(["emptied", "emptied", "emptied", "jammed"]):
                rows.append(dict(angle=0.0, opening=d, model="plastic", release=name, status=status,
                                 emptied=status == "emptied", empty_time=base * factor + k if status == "emptied" else np.nan,
                                 n_jams=jams, n_kicks=2 * jams, release_energy_max=0.1 * factor))
    table = release_table(pd.DataFrame(rows), [tap, kick])
    assert table.release.tolist() == [tap, kick, tap, kick]
    first = table.iloc[0]
    assert (first.runs, first.emptied, first.jammed) == (4, 3, 1)
    assert first.empty_time == pytest.approx(61.0) and first.empty_time_sem == pytest.approx(1 / math.sqrt(3))
    assert first.empty_time_change == pytest.approx(0.0) and first.jams_change == 0
    assert table.iloc[1].empty_time_change == pytest.approx(91.0 / 61.0 - 1)
    assert table.iloc[3].empty_time_change == pytest.approx(61.0 / 41.0 - 1)
    assert table.iloc[3].jams_change == pytest.approx(5.0)
    assert table.iloc[1].release_energy_max == pytest.approx(0.15)
