"""Analyses on synthetic data with known answers."""

import numpy as np
import pandas as pd
import pytest

from hopper_sim.analysis.beverloo import empty_time_from_line, fit_beverloo
from hopper_sim.analysis.flux import flowing_time, part_rates, steady_rate
from hopper_sim.analysis.survival import exponential_tau, fit_tau_law, kaplan_meier


def synthetic_beverloo(rng, kd=0.0095, slopes={15.0: 0.8, 60.0: 1.1}, noise=0.01):
    angle, opening, rate = [], [], []
    for a, s in slopes.items():
        for d in np.arange(0.029, 0.0451, 0.002):
            for _ in range(3):
                y = s * (d - kd) * (1 + rng.normal(0, noise))
                angle.append(a), opening.append(d), rate.append(y**1.5)
    return angle, opening, rate


def test_beverloo_recovers_a_shared_intercept_and_per_angle_slopes():
    fit = fit_beverloo(*synthetic_beverloo(np.random.default_rng(0)))
    assert fit.kd == pytest.approx(0.0095, abs=5e-4)  # kd is extrapolated ~2 cm below the data
    assert fit.slopes[15.0] == pytest.approx(0.8, rel=0.02)
    assert fit.slopes[60.0] == pytest.approx(1.1, rel=0.02)
    assert fit.coefficient(60.0) == pytest.approx(1.1**1.5 / np.sqrt(9.81), rel=0.03)


def test_beverloo_intervals_cover_the_truth_95_percent_of_the_time():
    rng = np.random.default_rng(1)
    hits = np.zeros(3)
    for _ in range(300):
        fit = fit_beverloo(*synthetic_beverloo(rng))
        hits += [fit.kd_ci[0] <= 0.0095 <= fit.kd_ci[1],
                 fit.slopes_ci[15.0][0] <= 0.8 <= fit.slopes_ci[15.0][1],
                 fit.slopes_ci[60.0][0] <= 1.1 <= fit.slopes_ci[60.0][1]]
    assert np.all((hits / 300 > 0.91) & (hits / 300 < 0.985)), hits / 300


def test_beverloo_exact_data_and_the_thesis_experiment_line():
    # docs/model.md#thesis-numbers: 4.4918 (4.5 - 0.95) ^ 1.5 g/s empties 1024.65 g in 16.1 s.
    assert empty_time_from_line(0.95, 4.4918, 4.5) == pytest.approx(16.1, abs=0.05)
    d = np.array([2.9, 3.3, 3.7, 4.1, 4.5] * 2)
    a = np.array([15.0] * 5 + [60.0] * 5)
    s = np.where(a == 15.0, 3.7238, 4.4918)
    fit = fit_beverloo(a, d, (s * (d - 0.95)) ** 1.5)
    assert fit.kd == pytest.approx(0.95, abs=1e-8)
    assert fit.slopes[15.0] == pytest.approx(3.7238, rel=1e-8)


def test_beverloo_needs_enough_points():
    with pytest.raises(ValueError, match="needs more than 3 points"):
        fit_beverloo([15, 60, 60], [0.03, 0.03, 0.04], [1, 2, 3])


def test_kaplan_meier_matches_exponential_with_censoring():
    rng = np.random.default_rng(1)
    tau = 5.0
    t = rng.exponential(tau, 4000)
    c = rng.uniform(0, 15, t.size)
    duration = np.minimum(t, c)
    observed = t <= c
    km = kaplan_meier(duration, observed)
    for q in (1.0, 3.0, 6.0):
        k = np.searchsorted(km.time, q, side="right") - 1
        assert km.survival[k] == pytest.approx(np.exp(-q / tau), abs=0.02)
        assert km.low[k] <= np.exp(-q / tau) <= km.high[k]
    est = exponential_tau(duration, observed)
    assert est.low < tau < est.high
    assert est.tau == pytest.approx(tau, rel=0.05)


def test_exponential_tau_interval_is_exact():
    # Coverage of the chi-square interval over many synthetic campaigns (time-censored data).
    rng = np.random.default_rng(2)
    hits = 0
    for _ in range(400):
        t = rng.exponential(2.0, 15)
        cut = 3.0
        d, o = np.minimum(t, cut), t <= cut
        e = exponential_tau(d, o)
        hits += e.low <= 2.0 <= e.high
    assert 0.92 <= hits / 400 <= 0.98
    none = exponential_tau([1.0, 2.0], [False, False])
    assert none.tau == np.inf and none.high == np.inf and none.low > 0


def test_tau_law_recovers_alpha():
    d, kd, alpha = 0.0067, 0.01, 2.5
    D = np.linspace(0.025, 0.045, 6)
    tau = np.sqrt(d / 9.81) * ((D - kd) / d) ** alpha
    law = fit_tau_law(D, tau, kd, d)
    assert law.alpha == pytest.approx(alpha, rel=1e-9)
    assert law.prefactor == pytest.approx(1.0, rel=1e-9)


def test_steady_rate_removes_jam_downtime():
    # 1 unit per 0.01 s, but a stop from 2 s to 5 s: the steady rate is still 100 per second.
    t1 = np.arange(0.0, 2.0, 0.01)
    t2 = 5.0 + np.arange(0.0, 2.0, 0.01)
    times = np.concatenate([t1, t2])
    rate = steady_rate(times, np.ones(times.size), jam_time=[2.0], restart_time=[0.0, 5.0])
    assert rate == pytest.approx(100.0, rel=0.01)
    naive = steady_rate(times, np.ones(times.size))
    assert naive < 70
    assert flowing_time([1.0, 3.0, 6.0], np.array([[2.0, 5.0]])).tolist() == [1.0, 2.0, 3.0]


def test_the_full_study_cost_scales_by_the_full_size_runs_throughput():
    from hopper_sim.report import cost_basis, full_study_cost

    small = pd.DataFrame(dict(particle_steps_per_second=[4e6, 6e6, 5e6], threads=[1, 1, 1]))
    full = pd.DataFrame(dict(particle_steps_per_second=[8e6, 1.0e7], threads=[1, 1]))
    per_core, basis = cost_basis(small)
    assert per_core == pytest.approx(5e6) and "preset" in basis
    per_core, basis = cost_basis(small, full)
    assert per_core == pytest.approx(9e6) and "full-size" in basis and "9.00 million" in basis
    two_threads = pd.DataFrame(dict(particle_steps_per_second=[2 ** 0.9 * 1e7], threads=[2]))
    assert cost_basis(small, two_threads)[0] == pytest.approx(1e7)
    cost = pd.DataFrame(dict(part=["grid", "jamming"], runs=[3, 2], particle_steps=[3.6e10, 0.0]))
    est = full_study_cost(cost, 1e7)
    assert est["core_hours"] == pytest.approx(1.0) and est["runs"] == 5 and est["grid_runs"] == 3
    assert "expected_core_hours" not in est


def test_the_expected_cost_is_the_scheduled_one_times_the_fraction_the_runs_took():
    """Runs that took a quarter (15 deg) and a half (0 deg) of their scheduled particle-steps: a
    study's angles take the fraction of the nearest measured angle (the larger where two are
    as near), summed over the runs so that long runs weigh most."""
    from hopper_sim import campaign
    from hopper_sim.report import full_study_cost, scheduled_fraction

    def table(angle, share, n=3):
        rows = []
        for k in range(n):
            d, dt, count = 0.03 + 0.005 * k, 5e-5, 1000
            bound = campaign.scheduled_particle_steps(count, d, dt)
            rows.append(dict(angle=angle, opening=d, dt=dt, particles=count, wall_time=10.0,
                             particle_steps_per_second=share * bound / 10.0))
        return pd.DataFrame(rows)
    frac = scheduled_fraction(table(15.0, 0.25), table(0.0, 0.5, n=2), None)
    assert frac.angle.tolist() == [0.0, 15.0] and frac.runs.tolist() == [2, 3]
    assert np.allclose(frac.fraction, [0.5, 0.25]) and np.allclose(frac.largest, [0.5, 0.25])
    cost = pd.DataFrame(dict(part=["grid"] * 4, angle=[0.0, 7.5, 30.0, 60.0], runs=[1, 1, 1, 1],
                             particle_steps=[3.6e10] * 4))
    est = full_study_cost(cost, 1e7, frac)
    assert est["core_hours"] == pytest.approx(4.0)
    # 0: 0.5; 7.5, as near to both: the larger, 0.5; 30 and 60: nearest is 15, 0.25
    assert est["expected_core_hours"] == pytest.approx(0.5 + 0.5 + 0.25 + 0.25)


def test_part_rates_find_a_slow_tail_and_add_up_to_the_whole_discharge():
    """900 exits at 100 a second, then the last 100 spread over 4 s, and the hopper empty a
    second after the last exit: the parts before the tail run at 100 /s, the tail (to the empty
    time) at 20 /s, and the parts' seconds add up to the empty time, so their amounts over it
    are the whole discharge's flux."""
    t = np.concatenate([np.arange(1, 901) / 100.0, 9.0 + np.arange(1, 101) * 0.04])
    empty = 14.0
    parts = part_rates(t, np.ones_like(t), empty, (0.1, 0.5, 0.9))
    assert [(a, b) for a, b, _, _ in parts] == [(0.0, 0.1), (0.1, 0.5), (0.5, 0.9), (0.9, 1.0)]
    rates = [r for *_, r in parts]
    assert rates[:3] == pytest.approx([100.0, 100.0, 100.0])
    assert rates[3] == pytest.approx(20.0)
    assert sum(sec for _, _, sec, _ in parts) == pytest.approx(empty)
    assert sum(r * sec for *_, sec, r in parts) == pytest.approx(t.size)
    # the order of the record does not matter, nor do the amounts' units
    shuffled = np.random.default_rng(0).permutation(t.size)
    again = part_rates(t[shuffled], 2.0 * np.ones_like(t), empty, (0.1, 0.5, 0.9))
    assert [r for *_, r in again] == pytest.approx([2 * r for r in rates])


@pytest.mark.parametrize("fractions", [(0.5, 0.3), (0.0, 0.5), (0.5, 1.0), (), (0.2, 0.2)])
def test_part_rates_refuse_fractions_that_do_not_cut_the_discharge(fractions):
    with pytest.raises(ValueError, match="strictly increasing list of numbers between 0 and 1"):
        part_rates(np.arange(1.0, 11.0), np.ones(10), 11.0, fractions)


def test_part_rates_refuse_a_run_where_nothing_left():
    with pytest.raises(ValueError, match="no particle left"):
        part_rates(np.zeros(0), np.zeros(0), 5.0)


def _rows_on_the_experiments_lines(cases, scale=1.0):
    """Run rows (tables.run_row's columns) whose fluxes lie on the experiment's Beverloo lines
    times ``scale``, as cross-section rates (m^2/s)."""
    from hopper_sim.analysis.calibration import experiment_areal_density, experiment_targets

    rows = pd.DataFrame(cases, columns=["angle", "opening", "seed"])
    area = scale * experiment_targets(rows) / (1e4 * experiment_areal_density())
    rows["whole_area_rate"], rows["flowing_area_rate"], rows["steady_area_rate"] = area, 1.1 * area, 0.9 * area
    rows["path"] = [f"r{i}.nc" for i in range(len(rows))]
    return rows


def test_runs_beverloo_recovers_the_experiments_lines_from_runs_on_them():
    """Runs whose fluxes are the experiment's lines give back its kd and slopes; runs at a
    fraction s of them keep kd and scale the slopes by s^(2/3); the steady observable is read
    from its own column."""
    from hopper_sim.analysis.calibration import runs_beverloo

    cases = [(15, 0.029, 0), (15, 0.045, 0), (60, 0.029, 0), (60, 0.037, 1), (60, 0.045, 0)]
    res = runs_beverloo(_rows_on_the_experiments_lines(cases))
    fit = res["fit"]
    assert fit.kd == pytest.approx(0.95, abs=1e-6) and res["experiment_kd"] == 0.95
    assert fit.slopes[15.0] == pytest.approx(3.7238, rel=1e-6)
    assert fit.slopes[60.0] == pytest.approx(4.4918, rel=1e-6)
    pts = res["points"]
    assert np.allclose(pts.flux, pts.experiment) and np.allclose(pts.fit, pts.experiment)
    assert list(pts.seed) == [0, 0, 0, 1, 0]
    half = runs_beverloo(_rows_on_the_experiments_lines(cases, 0.5), observable="steady_rate")["fit"]
    assert half.kd == pytest.approx(0.95, abs=1e-6)
    assert half.slopes[60.0] == pytest.approx(4.4918 * 0.45 ** (2 / 3), rel=1e-6)
    flowing = runs_beverloo(_rows_on_the_experiments_lines(cases, 0.5), observable="flowing_time")["fit"]
    assert flowing.slopes[15.0] == pytest.approx(3.7238 * 0.55 ** (2 / 3), rel=1e-6)


def test_runs_beverloo_refuses_runs_that_cannot_determine_the_fit():
    from hopper_sim.analysis.calibration import runs_beverloo

    with pytest.raises(ValueError, match="every run has opening 0.045"):
        runs_beverloo(_rows_on_the_experiments_lines([(15, 0.045, 0), (60, 0.045, 0), (60, 0.045, 1),
                                                      (15, 0.045, 1)]))
    with pytest.raises(ValueError, match="3 runs at 2 angle"):
        runs_beverloo(_rows_on_the_experiments_lines([(15, 0.029, 0), (15, 0.045, 0), (60, 0.045, 0)]))
    rows = _rows_on_the_experiments_lines([(15, 0.029, 0), (15, 0.045, 0), (60, 0.029, 0), (60, 0.045, 0)])
    rows.loc[2, "whole_area_rate"] = np.nan  # a run that did not empty
    with pytest.raises(ValueError, match="r2.nc: did not empty"):
        runs_beverloo(rows)


def test_the_whole_discharge_flux_with_and_without_the_stops_at_jams():
    """Two jams, freed after 1 s and 0.5 s, in a 10 s discharge: with the stops the flux is the
    particles' cross-section over 10 s, without them over 8.5 s; a run that did not empty has
    neither."""
    import xarray as xr

    from hopper_sim.analysis.flux import whole_discharge_area_flux

    radius = np.full(40, 0.003)
    ds = xr.Dataset({"exit_radius": ("exit", radius), "jam_time": ("jam", [2.0, 6.0]),
                     "restart_time": ("restart", [0.0, 3.0, 6.5]), "emptied": ((), 1),
                     "empty_time": ((), 10.0)})
    area = float(np.sum(np.pi * radius ** 2))
    assert whole_discharge_area_flux(ds, jams=True) == pytest.approx(area / 10.0)
    assert whole_discharge_area_flux(ds) == pytest.approx(area / 8.5)
    assert np.isnan(whole_discharge_area_flux(ds.assign(emptied=0)))


def test_the_full_size_section_sets_the_grids_container_beside_the_full_hopper():
    import pandas as pd

    from hopper_sim.report import box_against_full_size, full_size_section

    base = dict(angle=60.0, opening=0.045, model="plastic", particles=8750, status="emptied", n_jams=0,
                wall_time=1.0, threads=1, particle_steps_per_second=1e7)
    full = pd.DataFrame([dict(base, seed=0, emptied=True, mass_discharged=1.0, empty_time=10.0, steady_mass_rate=0.09)])
    grid = pd.DataFrame([dict(base, seed=s, emptied=e, mass_discharged=0.2, empty_time=3.0, steady_mass_rate=r)
                         for s, e, r in ((0, True, 0.08), (1, True, 0.06), (2, False, 0.5))])
    both = box_against_full_size(full, grid)
    assert len(both) == 1 and both.runs_grid[0] == 2  # the run that did not empty is left out
    assert both.whole_full[0] == pytest.approx(100.0) and both.steady_full[0] == pytest.approx(90.0)
    assert both.steady_grid[0] == pytest.approx(70.0) and both.ratio[0] == pytest.approx(100 / 70)
    text = "\n".join(full_size_section(full, grid))
    assert "full whole / grid steady" in text and "1.429" in text
    # a case the grid does not run has no row
    assert box_against_full_size(full, grid.assign(angle=30.0)).empty
