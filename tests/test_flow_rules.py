"""The discharge's flow rules on synthetic sequences (no simulation): what an experimenter sees
after each check (exits, particles left, the top-most height, the outlet's rms speed) and the
verdict: go on, release, or stop with a status and an empty time."""

import math

import numpy as np
import pytest

from hopper_sim.scene import config
from hopper_sim.scene.flow_rules import GO_ON, RELEASE, STOP, DischargeRules, FlowMonitor, outlet_rms_speed

DT = 0.002  # s between checks


def rules(**sets):
    cfg = config.resolve({}, [f"{k}={v}" for k, v in sets.items()])
    j = cfg["jam"]
    return DischargeRules(cfg, 1000, FlowMonitor(j["window"], j["speed"], j["max_failed_kicks"])), cfg


class Feed:
    """Drives the rules as the discharge loop does, from a script of exits and outlet speeds."""

    def __init__(self, r, n=1000):
        self.r, self.left, self.exits, self.empty = r, n, [], math.nan
        self.releases, self.t = [], 0.0

    def check(self, exits_now=0, top=0.3, rms=0.0):
        self.t = round(self.t + DT, 9)
        if exits_now:
            self.exits.extend([self.t] * exits_now)
            self.left -= exits_now
            self.r.monitor.exits(self.t)
        v = self.r.after_check(self.t, self.exits, exits_now, self.left, top, lambda: rms, self.empty)
        if v.status == "emptied":
            self.empty = v.empty_time
        if v.action == RELEASE:
            self.r.monitor.kicked(self.t)
            self.releases.append(self.t)
        return v

    def until(self, predicate, **kw):
        for _ in range(200000):
            v = self.check(**kw)
            if predicate(v):
                return v
        raise AssertionError("no verdict")


def test_sloped_hopper_empties_when_the_top_particle_passes_the_outlet_and_runs_one_second_on():
    r, _ = rules(**{"hopper.angle": 60})
    f = Feed(r)
    for _ in range(500):
        assert f.check(exits_now=1).action == GO_ON
    v = f.check(exits_now=1, top=-0.001)
    assert (v.action, v.status, v.empty_time) == (GO_ON, "emptied", f.t)
    t_empty = f.t
    v = f.until(lambda v: v.action == STOP, top=-0.01)
    assert v.empty_time == t_empty and f.t - t_empty == pytest.approx(DischargeRules.AFTER_EMPTY, abs=1.5 * DT)


def test_a_stop_is_a_jam_timed_at_its_last_exit_released_then_a_permanent_jam():
    r, cfg = rules(**{"hopper.angle": 30, "jam.max_failed_kicks": 3})
    f = Feed(r)
    for _ in range(100):
        f.check(exits_now=1, rms=0.2)
    last = f.t
    # Still moving: no jam however long no one leaves.
    for _ in range(400):
        assert f.check(rms=0.05).action == GO_ON
    v = f.until(lambda v: v.action != GO_ON, rms=0.001)
    assert v.action == RELEASE and r.monitor.jam_time == [last]
    assert f.t - last >= cfg["jam"]["window"]
    v = f.until(lambda v: v.action == STOP, rms=0.001)
    assert v.status == "jammed" and len(f.releases) == 3 and r.monitor.failed_kicks == 3
    # The releases came a window apart, and the permanent jam is still one jam.
    assert np.diff(f.releases) == pytest.approx([cfg["jam"]["window"]] * 2, abs=DT)
    assert len(r.monitor.jam_time) == 1


def test_a_release_that_frees_the_flow_restarts_it():
    r, _ = rules(**{"hopper.angle": 30})
    f = Feed(r)
    f.check(exits_now=2)
    f.until(lambda v: v.action == RELEASE)
    tap = f.releases[-1]
    f.check(exits_now=1)
    assert r.monitor.restart_time == [0.0, tap] and r.monitor.kick_released == [True]


def test_release_none_ends_the_run_at_its_first_jam():
    r, _ = rules(**{"hopper.angle": 30, "jam.release": "none"})
    f = Feed(r)
    f.check(exits_now=5)
    v = f.until(lambda v: v.action != GO_ON)
    assert (v.action, v.status, v.jam_ends_run) == (STOP, "jammed", True)
    assert f.releases == [] and len(r.monitor.jam_time) == 1


def test_max_time_censors_the_run():
    r, _ = rules(**{"hopper.angle": 30, "time.max_time": 1.0})
    f = Feed(r)
    v = f.until(lambda v: v.action == STOP, exits_now=1, rms=0.3)
    assert v.status == "max_time" and f.t == pytest.approx(1.0, abs=DT)


def test_flat_bottom_taps_after_the_end_of_flow_do_not_count():
    """theta = 0: the bed flows down to its dead zones (150 of 1000 left), stops; every tap then
    shakes one or two particles out. The end of flow is the last exit before the taps."""
    r, cfg = rules(**{"hopper.angle": 0})
    f = Feed(r)
    while f.left > 150:
        f.check(exits_now=1, rms=0.2)
    # The quiet stretch allows flat_trickle exits: the last of the flow count as its trickle.
    end = f.exits[-1 - cfg["empty"]["flat_trickle"]]
    v = GO_ON
    for _ in range(100000):
        just_tapped = f.releases and 0.05 < f.t - f.releases[-1] <= 0.05 + DT
        v = f.check(exits_now=1 if just_tapped else 0)
        if v.action == STOP:
            break
    assert v.status == "emptied" and v.empty_time == end
    assert len(f.releases) > 3  # the taps did shake particles out; none of them counted
    # The stops during the taps are no jams: only the end of flow remains.
    assert all(j < end for j in r.monitor.jam_time)
    assert all(s <= end for s in r.monitor.restart_time)


def test_flat_bottom_without_a_trickle_ends_after_the_quiet_window():
    r, cfg = rules(**{"hopper.angle": 0, "jam.max_failed_kicks": 1000})
    f = Feed(r)
    while f.left > 150:
        f.check(exits_now=1, rms=0.2)
    end = f.exits[-1 - cfg["empty"]["flat_trickle"]]
    v = f.until(lambda v: v.action == STOP)
    assert v.status == "emptied" and v.empty_time == end
    assert f.t - end == pytest.approx(cfg["empty"]["flat_window"], abs=1.5 * DT)


def test_a_flat_bottom_stop_above_the_residual_fraction_is_a_jam():
    r, _ = rules(**{"hopper.angle": 0, "jam.max_failed_kicks": 2})
    f = Feed(r)
    while f.left > 500:
        f.check(exits_now=1, rms=0.2)
    v = f.until(lambda v: v.action == STOP)
    assert v.status == "jammed" and len(f.releases) == 2


def test_outlet_probe_measures_only_the_particles_near_the_outlet():
    pos = np.array([[0.0, 0.01], [0.05, 0.0], [0.3, 0.2]])
    vel = np.array([[0.3, 0.4], [0.0, 0.1], [9.0, 9.0]])
    assert outlet_rms_speed(pos, vel, 0.1) == pytest.approx(math.sqrt((0.25 + 0.01) / 2))
    assert outlet_rms_speed(pos[2:], vel[2:], 0.1) == 0.0
