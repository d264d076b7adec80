"""Numerical checks: convergence order, the stability matrix subset, determinism."""

import math

import numpy as np
import pytest

from hopper_sim import stability
from hopper_sim.io.netcdf import to_dataset
from hopper_sim.scene import config
from hopper_sim.scene.discharge import run_discharge
from hopper_sim.verification import choose_safety, collision_study, discharge_errors, thornton_ning_max_overlap

import pandas as pd


def test_verlet_is_second_order_and_explicit_euler_first_order():
    v = collision_study("verlet", 0.05, speeds=(0.5,))
    v2 = collision_study("verlet", 0.2, speeds=(0.5,))
    e = collision_study("euler", 0.05, speeds=(0.5,))
    e2 = collision_study("euler", 0.2, speeds=(0.5,))
    hertz = lambda df: df[df.law == "hertz"].iloc[0]  # noqa: E731
    # dt x4: overlap error x16 for a second-order scheme, x4 for a first-order one.
    ratio_v = hertz(v2).err_max_overlap / hertz(v).err_max_overlap
    ratio_e = hertz(e2).err_max_overlap / hertz(e).err_max_overlap
    assert 10 < ratio_v < 25
    assert 3 < ratio_e < 6
    assert hertz(e).err_restitution > 10 * hertz(v).err_restitution


def test_thornton_ning_max_overlap_matches_the_simulation():
    col = collision_study("verlet", 0.025, speeds=(0.5, 2.0))
    assert (col[col.law == "thornton_ning"].err_max_overlap < 1e-3).all()
    # Below yield it is Hertz's overlap.
    kn, m = 1.0e5, 1e-4
    assert thornton_ning_max_overlap(0.01, 10.0, kn, m) == pytest.approx((0.5 * m * 1e-4 / (0.4 * kn)) ** 0.4)


def test_choose_safety_takes_the_cheapest_that_meets_both_criteria():
    col = pd.DataFrame([dict(integrator="verlet", safety=s, stable=True, err_restitution=e, err_contact_time=e,
                             err_max_overlap=e) for s, e in [(0.05, 1e-4), (0.1, 5e-4), (0.2, 5e-3), (0.4, 3e-2)]])
    runs = []
    for s, rate in [(0.0125, 1.0), (0.05, 1.001), (0.1, 1.003), (0.2, 1.05), (0.4, 1.2)]:
        for seed, noise in enumerate([-0.01, 0.0, 0.01]):
            runs.append(dict(integrator="verlet", safety=s, seed=seed, stable=True, dt=s, rate=rate + noise,
                             wall_time=1 / s))
    dis = discharge_errors(pd.DataFrame(runs), ("verlet", 0.0125))
    # 0.2 passes the collision test but its rate error (5 %) exceeds the 0.58 % standard error.
    assert choose_safety(col, dis) == 0.1


@pytest.mark.parametrize("name", ["stiffness 200 GPa (steel)", "impact 10 m/s", "impact 10 m/s, steel",
                                  "size ratio 10:1", "user dt 30x automatic", "user dt 2.4x automatic",
                                  "opening below small diameter"])
def test_stability_matrix_subset(name):
    res = stability.run_case(name)
    if name == "impact 10 m/s":
        # 4.8 MPa spheres at 10 m/s overlap beyond the law's range although dt resolves the contact.
        assert res["outcome"] == "stopped" and "too violent" in res["detail"] and "safe: " in res["detail"]
    elif name == "user dt 30x automatic":
        assert res["outcome"] == "refused" and "stability limit" in res["detail"]
    else:
        assert res["outcome"] == "ok", res
        if math.isfinite(res["energy_drift"]):
            assert res["energy_drift"] < 1e-3
        assert res["max_overlap"] < 0.3
    if name == "user dt 2.4x automatic":
        assert "warned" in res["detail"]
    if name == "opening below small diameter":
        assert res["detail"].startswith("jammed, 0/")


def test_two_thread_runs_are_bit_identical():
    cfg = config.resolve({"container": {"width": 0.1, "height": 0.2}, "hopper": {"angle": 60, "opening": 0.03},
                          "particles": {"count": 120}, "threads": 2,
                          "output": {"frames_per_second": 10, "force_times": [0.1]}})
    a = to_dataset(run_discharge(cfg, progress=False))
    b = to_dataset(run_discharge(cfg, progress=False))
    for name in a.data_vars:
        if name in ("wall_time", "particle_steps_per_second"):
            continue
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


def test_stop_time_counts_released_jams_and_a_last_one_to_the_end():
    from hopper_sim.verification import stop_time

    assert stop_time([], [0.0], 3.0) == 0.0
    assert stop_time([1.0, 2.0], [0.0, 1.3, 2.5], 3.0) == pytest.approx(0.8)
    assert stop_time([1.0, 2.0], [0.0, 1.3], 3.0) == pytest.approx(0.3 + 1.0)  # the last never released


def test_plate_dt_summary_compares_each_step_with_the_default():
    from hopper_sim.verification import plate_dt_summary

    rows = [dict(dt_factor=f, seed=s, stable=True, dt=1e-5 * f, rate=r, jams=j, stop_time=st,
                 status="emptied", wall_time=1.0)
            for f, shift in ((1.0, 0.0), (0.5, 0.1))
            for s, (r, j, st) in enumerate([(1.0, 2, 0.5), (1.2, 3, 0.7), (0.8, 1, 0.3)])
            for r, j, st in [(r + shift, j, st)]]
    out = plate_dt_summary(pd.DataFrame(rows))
    assert list(out.dt_factor) == [1.0, 0.5] and (out.seeds == 3).all() and out.stable.all()
    assert out.rate.iloc[1] - out.rate.iloc[0] == pytest.approx(0.1)
    # equal spreads: z = difference / (sqrt(2) standard errors)
    assert out.rate_z.iloc[1] == pytest.approx(0.1 / (math.sqrt(2) * 0.2 / math.sqrt(3)))
    assert out.jams_z.iloc[1] == 0.0 and out.stop_time_z.iloc[0] == 0.0


def test_the_plates_case_runs_at_dt_and_dt_over_two():
    """A tiny version of the work-precision study's plates case: disks with face friction."""
    from hopper_sim.verification import PLATE_SCENE, merged_scene, plate_run

    scene = merged_scene({"particles": {"count": 40}, "time": {"max_time": 0.3}}, PLATE_SCENE)
    a, b = (plate_run(f, 0, scene) for f in (1.0, 0.5))
    assert a["stable"] and b["stable"] and b["dt"] == pytest.approx(a["dt"] / 2, rel=1e-12)
    for r in (a, b):
        assert r["jams"] >= 0 and r["stop_time"] >= 0.0 and r["out"] > 0


def test_the_disks_default_step_keeps_the_damped_collisions_restitution_within_one_percent():
    """The disks' default safety (contact/units.py) against the elastic law integrated to 1e-11,
    the calibration's damping (e = 0.7 at 0.5 m/s), pair and wall; the next candidate, 0.15,
    does not meet it. The contact time lengthens at first order (the damping from the half-step
    velocity), which the discharge study shows does not move the rate or the jams."""
    from hopper_sim.contact.units import time_step_safety
    from hopper_sim.verification import disk_collision_study

    at_default = disk_collision_study("verlet", time_step_safety("elastic", "disk"))
    assert (at_default.err_restitution < 0.01).all()
    assert disk_collision_study("verlet", 0.15, speeds=(1.0,)).err_restitution.max() > 0.01
