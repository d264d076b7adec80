"""The calibration's fit (hopper_sim.analysis.calibration) on synthetic data with a known optimum:
designed "runs" of a known flux law flux(mu; angle, D) plus seed noise, whose value at mu* is the
experiment's Beverloo line; and the design and run lists of campaign."""

import numpy as np
import pandas as pd
import pytest
from scipy.stats import qmc

from hopper_sim import campaign
from hopper_sim.analysis import calibration as cal
from hopper_sim.analysis.reference import beverloo_reference, thesis_values

EXP = beverloo_reference()["experiment"]
SLOPE = {float(k): v for k, v in EXP["slope_by_angle"].items()}
MU_TRUE = 0.55
NAME = "friction.particle"
BOUNDS = [(0.2, 0.9)]
OPENINGS = (0.029, 0.035, 0.041, 0.045)


def law(mu, angle, opening, shift=0.0):
    """Flux (g/s): the experiment's line at mu* (+ shift at 60 deg), steeper and with a smaller kd
    at lower friction."""
    star = MU_TRUE + (shift if angle == 60.0 else 0.0)
    return cal.line_flux(EXP["kd"] + 1.0 * (mu - star), SLOPE[angle] * (1 + 0.8 * (star - mu)), 100 * opening)


def runs(rng, points=8, seeds=3, angles=(15.0, 60.0), openings=OPENINGS, noise=0.03, shift=0.0):
    mus = qmc.scale(qmc.LatinHypercube(1, seed=int(rng.integers(2**31))).random(points), [0.2], [0.9])[:, 0]
    rows = [dict(point=p, angle=a, opening=d, seed=s, role="fit", flux=law(mu, a, d, shift) * (1 + noise * rng.normal()),
                 **{NAME: mu})
            for p, mu in enumerate(mus) for a in angles for d in openings for s in range(seeds)]
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def fit():
    obs = runs(np.random.default_rng(1))
    return obs, cal.calibrate(obs, [NAME], BOUNDS, n_boot=100, rng=0)


def test_the_fit_recovers_the_known_friction_within_its_interval(fit):
    _, c = fit
    est, (lo, hi) = c.estimate[NAME], c.interval[NAME]
    assert abs(est - MU_TRUE) < 0.02
    assert lo <= MU_TRUE <= hi and lo <= est <= hi
    assert 0.002 < hi - lo < 0.1  # an interval, not a point, and not the whole range
    assert len(c.boot) == 100 and c.cases.fitted.all()


def test_residuals_are_the_targets_less_the_calibrated_predictions(fit):
    obs, c = fit
    pts = c.cases
    # the targets are the experiment's lines at each case
    for r in pts.itertuples():
        assert r.target == pytest.approx(float(cal.line_flux(EXP["kd"], SLOPE[r.angle], 100 * r.opening)))
    assert np.allclose(pts.residual, pts.target - pts.prediction)
    assert np.allclose(pts.z, pts.residual / pts.sigma)
    assert np.allclose(pts.prediction, c.predict(c.estimate))
    # sigma is the seed scatter of one run (3 % of the flux), found by the WhiteKernel
    assert np.all((pts.sigma > 0.015 * pts.target) & (pts.sigma < 0.06 * pts.target))
    assert np.all(np.abs(pts.z) < 2.5) and c.chi2 < 3 * len(pts)
    assert np.all((pts.lo <= pts.prediction) & (pts.prediction <= pts.hi))
    # a wrong estimate has larger residuals: the optimum is an optimum
    worse = c.predict({NAME: c.estimate[NAME] + 0.1})
    assert np.sum(((worse - pts.target) / pts.sigma) ** 2) > c.chi2 + 10


def test_the_interval_covers_the_truth_in_most_repetitions():
    """The experiment is one noisy realisation too: targets = law(mu*) x (1 + noise)."""
    rng = np.random.default_rng(7)
    covered, reps = 0, 8
    for k in range(reps):
        obs = runs(rng, points=6, seeds=2, angles=(15.0,), openings=(0.029, 0.037, 0.045))
        cases = cal.case_table(obs)
        targets = [law(MU_TRUE, a, d) * (1 + 0.03 * rng.normal()) for a, d in zip(cases.angle, cases.opening)]
        c = cal.calibrate(obs, [NAME], BOUNDS, targets=targets, n_boot=40, rng=k)
        lo, hi = c.interval[NAME]
        covered += lo <= MU_TRUE <= hi
    assert covered >= 6  # 95 % nominal; 5 of 8 or fewer happens with probability 0.6 %


def test_the_holdout_fit_on_15_degrees_predicts_60_degrees():
    obs = runs(np.random.default_rng(3), points=6, seeds=2)
    ho = cal.calibrate(obs, [NAME], BOUNDS, fit_angles=[15], n_boot=30, rng=0)
    pts = ho.cases
    assert pts.fitted.tolist() == [a == 15.0 for a in pts.angle]
    assert abs(ho.estimate[NAME] - MU_TRUE) < 0.03
    predicted = pts[pts.angle == 60.0]
    assert np.all(np.abs(predicted.z) < 3)  # the 60 deg line follows from the 15 deg one
    # where the 60 deg line has another optimum, the hold-out check says so
    bad = runs(np.random.default_rng(3), points=6, seeds=2, shift=0.2)
    ho_bad = cal.calibrate(bad, [NAME], BOUNDS, fit_angles=[15], n_boot=0)
    miss = ho_bad.cases[ho_bad.cases.angle == 60.0]
    assert np.all(np.abs(miss.z) > 3) and np.all(miss.residual < 0)  # the model flows too fast there


def test_the_calibrated_numbers_sit_on_the_experiments_line(fit):
    _, c = fit
    nums = cal.calibrated_numbers(c).set_index(["quantity", "angle"])
    kd = nums.loc[("kd", np.nan)] if ("kd", np.nan) in nums.index else nums[nums.index.get_level_values(0) == "kd"].iloc[0]
    assert abs(float(kd.value) - EXP["kd"]) < 0.15 and kd.lo <= kd.value <= kd.hi
    for a, s in SLOPE.items():
        row = nums.loc[("slope", a)]
        assert float(row.value) == pytest.approx(s, rel=0.05)
    empty = nums.loc[("empty_time", 60.0)]
    flux60 = c.cases.set_index(["angle", "opening"]).loc[(60.0, 0.045), "prediction"]
    assert float(empty.value) == pytest.approx(1024.65 / flux60)
    table = cal.fidelity_table(c)
    assert set(table.source) == {"experiment", "thesis", "calibrated"}
    exp = table[(table.source == "experiment") & (table.quantity == "empty_time")]
    assert sorted(exp.value) == sorted(q["experiment"] for q in thesis_values()["empty_time"])


def test_two_parameters_are_recovered():
    """flux depends on mu (slope) and on the plate friction (kd): one optimum in the box."""
    rng = np.random.default_rng(5)
    star = (0.55, 0.3)
    pts = qmc.scale(qmc.LatinHypercube(2, seed=0).random(14), [0.2, 0.0], [0.9, 0.6])
    rows = []
    for p, (mu, mp) in enumerate(pts):
        for a in (15.0,):
            for d in OPENINGS:
                f = cal.line_flux(EXP["kd"] + 1.5 * (mp - star[1]), SLOPE[a] * (1 + 0.8 * (star[0] - mu)), 100 * d)
                for s in range(2):
                    rows.append(dict(point=p, angle=a, opening=d, seed=s, role="fit",
                                     flux=f * (1 + 0.02 * rng.normal()), mu=mu, mp=mp))
    c = cal.calibrate(pd.DataFrame(rows), ["mu", "mp"], [(0.2, 0.9), (0.0, 0.6)], n_boot=20, rng=0)
    assert c.estimate["mu"] == pytest.approx(star[0], abs=0.04)
    assert c.estimate["mp"] == pytest.approx(star[1], abs=0.06)
    assert c.interval["mu"][0] <= star[0] <= c.interval["mu"][1]


def test_the_experiment_flux_of_an_area_rate():
    """The experiment's whole fill, as disk cross-section, leaving in T seconds is 1024.65 g / T."""
    a = thesis_values()["apparatus"]
    area_m2 = a["particles"] * sum(f * np.pi * (d / 100) ** 2 / 4 for f, d in zip(a["number_fractions"], a["diameters"]))
    assert float(cal.experiment_flux(area_m2 / 16.0)) == pytest.approx(a["total_mass"] / 16.0)


CFG = {"preset": {"name": "t"}, "calibration": {
    "scene": {"container": {"width": 0.10, "height": 0.20}, "particles": {"count": 60}},
    "model": {"particles": {"shape": "disk"}, "material": {"model": "elastic"}, "plates": {"load": 0.2}},
    "parameters": {"friction.particle": [0.2, 0.9], "plates.friction": [0.0, 0.6]},
    "design": {"points": 5, "seed": 3}, "seeds": 2, "angles": [15, 60], "openings": [0.03, 0.04],
    "checks": [{"angle": 0, "opening": 0.03}]}}


def test_the_design_is_a_seeded_latin_hypercube_within_the_ranges():
    d = campaign.calibration_design(CFG)
    assert d == campaign.calibration_design(CFG) and len(d) == 5
    mu = np.array([p["friction.particle"] for p in d])
    assert np.all((mu >= 0.2) & (mu <= 0.9))
    assert sorted(np.floor((mu - 0.2) / 0.7 * 5).astype(int)) == [0, 1, 2, 3, 4]  # one per stratum
    other = dict(CFG, calibration=dict(CFG["calibration"], design={"points": 5, "seed": 4}))
    assert campaign.calibration_design(other) != d


def test_the_calibration_runs_are_campaign_runs_with_their_own_scenes():
    files = campaign.calibration_run_files(CFG)
    listing = pd.DataFrame(campaign.calibration_listing(CFG))
    # (5 points + the reference) x (4 fitted cases + 1 check) x 2 seeds, each its own scene
    assert len(files) == len(listing) == 6 * 5 * 2 == listing.scene_hash.nunique()
    assert set(listing.path) == set(files)
    design = listing[listing.point >= 0]
    assert (design.model == "elastic").all() and (listing[listing.point < 0].model == "plastic").all()
    one = files[design.path.iloc[0]]
    assert one["particles"]["shape"] == "disk" and one["plates"]["load"] == 0.2
    assert one["friction"]["particle"] == design["friction.particle"].iloc[0]
    assert sorted(listing.role.unique()) == ["check", "fit"]
    assert all(p.startswith("results/t/runs/angle~") for p in files)
    cost = campaign.calibration_cost(CFG)
    assert cost["runs"] == 60 and 0 < cost["core_hours"] < 1


def test_the_reports_fidelity_section_sets_the_sources_side_by_side(fit, tmp_path):

    from hopper_sim.report import fidelity_section

    obs, c = fit
    ho = cal.calibrate(obs, [NAME], BOUNDS, fit_angles=[15], n_boot=10, rng=0)
    ref = obs[obs.point == 0].assign(point=-1)  # stands in for the thesis-model runs
    fits = {"all": c, "holdout": ho}
    paths = [tmp_path / f"{n}.csv" for n in ("calibration", "calibration_points", "calibration_fidelity")]
    cal.parameter_table(fits).to_csv(paths[0], index=False)
    cal.point_table(fits).to_csv(paths[1], index=False)
    cal.fidelity_table(c, ref, ho).to_csv(paths[2], index=False)
    text = "\n".join(fidelity_section([str(p) for p in paths]))
    assert text.startswith("## Fidelity")
    header = next(line for line in text.splitlines() if "experiment" in line and "ours, calibrated" in line)
    for col in ("thesis DEM (plastic)", "ours, thesis' model", "ours, calibrated on 15° only"):
        assert col in header
    kd = next(line for line in text.splitlines() if line.startswith("| kd (cm)"))
    assert "0.95" in kd and "1.51" in kd
    assert "empty time (s) 60° / 4.5 cm" in text and "Hold-out" in text
    assert fidelity_section([]) == []
    assert fidelity_section(None) == []


def test_the_calibrated_thesis_preset_is_a_valid_campaign(fit):
    """The thesis preset with disks and the estimates: its grid, survival, snapshot and release
    study run the calibrated model; every one of its scenes resolves."""
    from pathlib import Path

    import yaml
    from snakemake.utils import validate

    root = Path(__file__).resolve().parents[1]
    thesis = yaml.safe_load((root / "config" / "thesis.yaml").read_text())
    _, c = fit
    names = list(thesis["calibration"]["parameters"])
    fake = cal.Calibration(names, [tuple(thesis["calibration"]["parameters"][n]) for n in names],
                           {names[0]: 0.61234567, names[1]: 0.25}, {names[0]: (0.5, 0.7), names[1]: (0.1, 0.4)},
                           1.0, c.cases, c.boot, c.boot_predictions)
    out = cal.calibrated_preset(thesis, fake)
    assert list(out)[0] == "preset" and out["preset"]["name"] == "calibrated" and "calibration" not in out
    assert out["scene"]["friction"]["particle"] == 0.6123 and out["scene"]["plates"] == {"load": 0.2, "friction": 0.25}
    assert out["scene"]["particles"] == {"count": 8750, "shape": "disk"}
    assert out["grid"]["models"] == ["elastic"] and out["grid"]["openings"] == thesis["grid"]["openings"]
    assert {s["model"] for s in out["survival"]} == {"elastic"} and out["snapshot"]["model"] == "elastic"
    assert out["release_study"]["scene"]["particles"]["shape"] == "disk"
    assert out["jamming"] == thesis["jamming"]
    validate(out, str(root / "workflow" / "schemas" / "config.schema.yaml"))
    campaign.check_all(out)
    assert len(campaign.run_files(out)) == len(thesis["grid"]["angles"]) * len(thesis["grid"]["openings"]) + 38


def test_a_bad_parameter_range_or_key_is_refused_naming_it():
    from hopper_sim.errors import ParameterError

    bad = dict(CFG, calibration=dict(CFG["calibration"], parameters={"friction.particle": [0.9, 0.2]}))
    with pytest.raises(ParameterError, match=r"calibration.parameters.friction.particle = \[0.9, 0.2\]"):
        campaign.calibration_design(bad)
    bad = dict(CFG, calibration=dict(CFG["calibration"], parameters={"friction.particel": [0.2, 0.9]}))
    with pytest.raises(ParameterError, match="calibration run point=0 .*friction"):
        campaign.calibration_run_files(bad)


def test_a_model_that_cannot_reach_the_experiment_gets_wider_intervals_and_is_named(fit, tmp_path):
    """60 deg has its optimum elsewhere: fitting both lines leaves chi2/dof >> 1; the interval
    widens by the Birge ratio and the report names the point that resists."""

    from hopper_sim.report import fidelity_section

    obs, good = fit
    bad = cal.calibrate(runs(np.random.default_rng(1), shift=0.2), [NAME], BOUNDS, n_boot=60, rng=0)
    assert good.birge == pytest.approx(1.0) and bad.birge > 3
    width = lambda c: c.interval[NAME][1] - c.interval[NAME][0]  # noqa: E731
    assert width(bad) > 2 * width(good)
    fits = {"all": bad}
    paths = [tmp_path / f"{n}.csv" for n in ("calibration", "calibration_points", "calibration_fidelity")]
    cal.parameter_table(fits).to_csv(paths[0], index=False)
    cal.point_table(fits).to_csv(paths[1], index=False)
    cal.fidelity_table(bad).to_csv(paths[2], index=False)
    text = "\n".join(fidelity_section([str(p) for p in paths]))
    assert "the point that resists most is θ = " in text and "Birge" in text


# --- the box correction (calibration.flux_ratio) -------------------------------------------------

ANCHORS = [{"angle": 15, "opening": 0.03, "ratio": 1.05}, {"angle": 15, "opening": 0.04, "ratio": 1.25},
           {"angle": 60, "opening": 0.035, "ratio": 1.1}]


def test_anchored_box_corrections_interpolate_per_angle_in_the_opening():
    cases = pd.DataFrame({"angle": [15.0, 15.0, 15.0, 15.0, 60.0, 60.0],
                          "opening": [0.02, 0.03, 0.0325, 0.05, 0.029, 0.045]})
    r = cal.case_ratios(ANCHORS, cases)
    assert np.allclose(r, [1.05, 1.05, 1.10, 1.25, 1.1, 1.1])  # held beyond the anchors, linear between
    assert np.allclose(cal.case_ratios(1.2, cases), 1.2)
    with pytest.raises(ValueError, match=r"calibration.flux_ratio has no anchor at angle 0 \(anchors at 15, 60\)"):
        cal.case_ratios(ANCHORS, pd.DataFrame({"angle": [0.0], "opening": [0.029]}))


def test_the_fit_with_measured_box_corrections_recovers_the_truth_and_one_without_them_does_not():
    """The small box flows slower than the full hopper by r(angle, D); the experiment is the full
    hopper. With the anchors the fit finds mu*; treating the box as full size (1) misses it."""
    rng = np.random.default_rng(11)
    obs = runs(rng, points=8, seeds=2, openings=(0.03, 0.035, 0.04), noise=0.01)
    anchors = ANCHORS[:2] + [{"angle": 60, "opening": 0.03, "ratio": 1.1}]
    obs["flux"] /= cal.case_ratios(anchors, obs)  # what the small box measures
    right = cal.calibrate(obs, [NAME], BOUNDS, ratio=anchors, n_boot=20, rng=0)
    wrong = cal.calibrate(obs, [NAME], BOUNDS, ratio=1.0, n_boot=0)
    assert abs(right.estimate[NAME] - MU_TRUE) < 0.02 and right.birge < 1.5
    assert right.interval[NAME][0] <= MU_TRUE <= right.interval[NAME][1]
    assert wrong.estimate[NAME] < MU_TRUE - 0.05 and wrong.birge > 2  # too little friction, and a misfit
    assert np.allclose(right.cases.flux_ratio, cal.case_ratios(anchors, right.cases))
    assert np.allclose(right.predict(right.estimate), right.cases.prediction)


def _run_ds(exit_times, radii, empty_time, emptied=True, jams=(), restarts=()):
    import xarray as xr

    n = len(exit_times)
    return xr.Dataset({"exit_time": ("exit", np.asarray(exit_times, float)),
                       "exit_radius": ("exit", np.full(n, radii)), "exit_mass": ("exit", np.ones(n)),
                       "jam_time": ("jam", np.asarray(jams, float)),
                       "restart_time": ("restart", np.r_[0.0, np.asarray(restarts, float)]),
                       "empty_time": empty_time, "emptied": emptied, "n_jams": len(jams)})


def test_the_box_ratio_is_the_whole_discharge_flux_over_the_small_steady_rate():
    """A full run of 1000 exits over 10 s (its rate falling), two small runs at a steady 80 and 120
    per second: the ratio is (1000 r^2 pi / 10) / (100 r^2 pi), with the seed scatter's error."""
    t_full = 10.0 * np.sqrt(np.linspace(0.0, 1.0, 1000))  # a rate that grows: its whole-run mean is not its 20-80 % rate
    small = [_run_ds(np.arange(200) / rate, 0.003, 200 / rate) for rate in (80.0, 120.0)]
    out = cal.box_flux_ratio([_run_ds(t_full, 0.003, 10.0)], small)
    assert out["ratio"] == pytest.approx(100.0 / 100.0, rel=0.02) and out["small_runs"] == 2
    assert np.isnan(out["ratio_se"])  # one full-size seed: no scatter to give
    two = cal.box_flux_ratio([_run_ds(t_full, 0.003, 10.0), _run_ds(t_full * 1.25, 0.003, 12.5)], small)
    assert two["ratio"] == pytest.approx((100 + 80) / 2 / 100, rel=0.02)
    rel = np.hypot(np.std([100, 80], ddof=1) / np.sqrt(2) / 90, np.std([80, 120], ddof=1) / np.sqrt(2) / 100)
    assert two["ratio_se"] == pytest.approx(two["ratio"] * rel, rel=0.03)
    # a jam that stood 2.5 s before its tap: the ratio leaves the stop out, ratio_with_jams keeps it
    t_jam = np.where(t_full < 4.0, t_full, t_full + 2.5)
    jammed = cal.box_flux_ratio([_run_ds(t_jam, 0.003, 12.5, jams=[4.0], restarts=[6.5])], small)
    assert jammed["ratio"] == pytest.approx(out["ratio"]) and jammed["full_jams"] == 1
    assert jammed["ratio_with_jams"] == pytest.approx(out["ratio"] * 10.0 / 12.5)
    with pytest.raises(ValueError, match="emptied full-size runs"):
        cal.box_flux_ratio([_run_ds(t_full, 0.003, 10.0, emptied=False)], small)


def test_anchors_must_cover_every_angle_and_the_reference_runs_need_their_own():
    from hopper_sim.errors import ParameterError

    base = dict(CFG["calibration"], checks=[])
    with pytest.raises(ParameterError, match="calibration.flux_ratio has no anchor at angle 60"):
        campaign.calibration_cases(dict(CFG, calibration=dict(base, flux_ratio=ANCHORS[:2])))
    with pytest.raises(ParameterError, match="calibration.reference_flux_ratio is missing"):
        campaign.calibration_cases(dict(CFG, calibration=dict(base, flux_ratio=ANCHORS)))
    with pytest.raises(ParameterError, match="calibration.flux_ratio has no anchor at angle 0"):
        campaign.calibration_cases(dict(CFG, calibration=dict(CFG["calibration"], flux_ratio=ANCHORS,
                                                              reference_flux_ratio=1.09)))
    ok = dict(CFG, calibration=dict(base, flux_ratio=ANCHORS, reference_flux_ratio=1.09))
    assert len(campaign.calibration_cases(ok)) == 4


def test_the_observable_picks_the_runs_steady_or_whole_discharge_rate():
    """steady_rate (small containers) or empty_time (the experiment's fill over empty time, for
    a design at full size), each as the experiment's mass flux; an old table without the column
    is refused by name."""
    listing = pd.DataFrame(dict(scene_hash=["a", "b"], point=[0, 0], role=["fit", "fit"], path=["pa", "pb"]))
    runs = pd.DataFrame(dict(scene_hash=["a", "b"], status=["emptied", "max_time"], angle=[60.0, 60.0],
                             opening=[0.045, 0.045], steady_area_rate=[2e-4, 1e-4],
                             whole_area_rate=[1.5e-4, np.nan], flowing_area_rate=[1.7e-4, np.nan]))
    steady = cal.observations(runs, listing)
    whole = cal.observations(runs, listing, "empty_time")
    flowing = cal.observations(runs, listing, "flowing_time")
    assert flowing.flux[0] == pytest.approx(float(cal.experiment_flux(1.7e-4))) and np.isnan(flowing.flux[1])
    assert np.allclose(steady.flux, cal.experiment_flux([2e-4, 1e-4]))
    assert whole.flux[0] == pytest.approx(float(cal.experiment_flux(1.5e-4))) and np.isnan(whole.flux[1])
    with pytest.raises(ValueError, match="needs the runs table's whole_area_rate column"):
        cal.observations(runs.drop(columns="whole_area_rate"), listing, "empty_time")
    with pytest.raises(ValueError, match="1 calibration runs are missing from the runs table, e.g. pb"):
        cal.observations(runs[runs.scene_hash == "a"], listing)


# --- the sequential design (issue 38): one parameter on a log scale, in rounds ------------------

SEQ_NAME = "plates.wedge"
SEQ_BOUNDS = (0.002, 0.05)
SEQ_TRUE = 0.011
SEQ_CASES = pd.DataFrame(dict(angle=[15.0, 15.0, 60.0, 60.0], opening=[0.029, 0.045, 0.029, 0.045],
                              role=["fit"] * 4))
ELASTICITY = -0.15  # d ln flux / d ln mu_p kappa, as the hand runs measured


def seq_law(value, angle, opening, miss=0.0):
    """Flux (g/s): the experiment's value at SEQ_TRUE, a power law of the parameter; ``miss``
    moves the 15 deg cases up and the 60 deg ones down by that fraction (a model wrong in kind)."""
    t = cal.sequential_targets(pd.DataFrame(dict(angle=[angle], opening=[opening])))[0]
    return t * (value / SEQ_TRUE) ** ELASTICITY * (1 + (miss if angle == 15.0 else -miss))


def seq_runs(values, rng, noise=(0.02, 0.004), miss=0.0, point0=0):
    """One run a value and case: windowed (2.9 cm) runs scatter by noise[0], whole ones by noise[1]."""
    rows = []
    for i, v in enumerate(values):
        for c in SEQ_CASES.itertuples():
            sd = noise[0] if c.opening < 0.035 else noise[1]
            rows.append(dict(point=point0 + i, angle=c.angle, opening=c.opening, seed=0, role="fit",
                             flux=seq_law(v, c.angle, c.opening, miss) * np.exp(sd * rng.normal()),
                             censored=False, bound=np.nan, rel_se=sd if c.opening < 0.035 else np.nan,
                             **{SEQ_NAME: v}))
    return pd.DataFrame(rows)


def test_a_check_run_once_at_the_estimate_is_its_own_prediction_and_moves_no_fit():
    """A check (0 deg / 2.9 cm) measured by one run at the estimate: its prediction is that run's
    flux, its band the run's scatter (+-1.96 sd in log flux), and the fit of the parameter is
    the same with it as without it; a check with no observed run has no prediction, and says so."""
    rng = np.random.default_rng(3)
    obs = seq_runs([0.004, 0.012, 0.03], rng)
    fit = cal.fit_sequential(obs, SEQ_NAME, SEQ_BOUNDS, SEQ_CASES, n_draws=300)
    est = fit.estimate[SEQ_NAME]
    check = dict(point=200, angle=0.0, opening=0.029, seed=0, role="check", flux=18.0, censored=False,
                 bound=np.nan, rel_se=0.03, **{SEQ_NAME: est})
    cases = pd.concat([SEQ_CASES, pd.DataFrame([dict(angle=0.0, opening=0.029, role="check")])], ignore_index=True)
    with_check = cal.fit_sequential(pd.concat([obs, pd.DataFrame([check])], ignore_index=True), SEQ_NAME,
                                    SEQ_BOUNDS, cases, n_draws=300)
    assert with_check.estimate[SEQ_NAME] == est and with_check.chi2 == pytest.approx(fit.chi2)
    row = with_check.cases[with_check.cases.role == "check"].iloc[0]
    assert not row.fitted and row.prediction == pytest.approx(18.0, rel=1e-9)
    assert np.log(row.hi / row.lo) == pytest.approx(2 * 1.96 * 0.03, rel=0.25)  # 300 draws
    assert "the estimate" in row.note
    jammed = dict(check, flux=np.nan, censored=True, bound=12.0)
    none = cal.fit_sequential(pd.concat([obs, pd.DataFrame([jammed])], ignore_index=True), SEQ_NAME,
                              SEQ_BOUNDS, cases, n_draws=50)
    row = none.cases[none.cases.role == "check"].iloc[0]
    assert not np.isfinite(row.prediction) and "no measured value" in row.note


def test_the_sequential_design_converges_on_a_known_parameter():
    """Round 0 at two values far from the truth; each round fits, proposes the ends of the
    interval, and runs them: the interval closes in on the truth and the design stops."""
    rng = np.random.default_rng(11)
    obs = seq_runs([0.004, 0.03], rng)
    widths, done = [], False
    for k in range(1, 6):
        fit = cal.fit_sequential(obs, SEQ_NAME, SEQ_BOUNDS, SEQ_CASES, n_draws=200, rng=k)
        lo, hi = fit.interval[SEQ_NAME]
        widths.append(np.log10(hi / lo))
        nxt = cal.propose(fit, sorted(set(obs[SEQ_NAME])), per_round=2, tolerance=0.2)
        if nxt["done"]:
            done = True
            break
        assert all(SEQ_BOUNDS[0] <= v <= SEQ_BOUNDS[1] for v in nxt["points"]) and len(nxt["points"]) >= 1
        obs = pd.concat([obs, seq_runs(nxt["points"], rng, point0=100 * k)], ignore_index=True)
    assert done and k <= 4
    assert lo <= SEQ_TRUE <= hi and widths[-1] <= 0.2
    assert abs(np.log10(fit.estimate[SEQ_NAME] / SEQ_TRUE)) < 0.08
    assert fit.cases.fitted.all() and np.all(np.abs(fit.cases.prediction / fit.cases.target - 1) < 0.03)


def test_a_censored_run_pushes_the_estimate_away_from_where_it_jammed():
    """A run that jammed for good at a large value says the flux there is below its bound: the
    response falls faster, so the experiment's flux is reached at a smaller value; dropping the
    run would lose that. A bound above the fitted response changes next to nothing."""
    rng = np.random.default_rng(3)
    obs = seq_runs([0.004, 0.008, 0.016], rng, noise=(0.02, 0.02))
    base = cal.fit_sequential(obs, SEQ_NAME, SEQ_BOUNDS, SEQ_CASES, n_draws=0)
    jam = seq_runs([0.04], rng, point0=9)
    low = jam.assign(censored=True, bound=jam.flux * 0.7, flux=np.nan)  # far below the law there
    pushed = cal.fit_sequential(pd.concat([obs, low]), SEQ_NAME, SEQ_BOUNDS, SEQ_CASES, n_draws=0)
    assert pushed.estimate[SEQ_NAME] < 0.93 * base.estimate[SEQ_NAME]
    assert (pushed.cases.censored_runs == 1).all()
    # a case whose runs jammed at all but one point is left out of the fit, and says so
    two = seq_runs([0.004, 0.016], rng)
    small = two.opening < 0.035
    two.loc[small & (two[SEQ_NAME] == 0.016), ["censored", "bound", "flux"]] = [True, 10.0, np.nan]
    part = cal.fit_sequential(two, SEQ_NAME, SEQ_BOUNDS, SEQ_CASES, n_draws=20)
    left = part.cases[part.cases.opening < 0.035]
    assert (~left.fitted).all() and left.note.str.contains("1 observed, 1 censored").all()
    assert part.cases[part.cases.opening > 0.035].fitted.all() and np.isnan(left.prediction).all()
    high = jam.assign(censored=True, bound=jam.flux * 1.3, flux=np.nan)  # consistent with the law
    same = cal.fit_sequential(pd.concat([obs, high]), SEQ_NAME, SEQ_BOUNDS, SEQ_CASES, n_draws=0)
    assert same.estimate[SEQ_NAME] == pytest.approx(base.estimate[SEQ_NAME], rel=0.03)


def test_the_discrepancy_term_keeps_the_weights_from_deciding():
    """A model that misses the experiment's angle dependence by 3 % either way: on the seed
    scatter alone (0.4 %) chi^2/dof is in the tens, whatever the parameter; with the stated
    3 % discrepancy it is about 1, and the estimate stays where the levels balance."""
    rng = np.random.default_rng(5)
    obs = seq_runs([0.004, 0.008, 0.016, 0.03], rng, noise=(0.004, 0.004), miss=0.03)
    obs["rel_se"] = np.nan
    fit = cal.fit_sequential(obs, SEQ_NAME, SEQ_BOUNDS, SEQ_CASES, discrepancy=0.03, n_draws=0)
    bare = cal.fit_sequential(obs, SEQ_NAME, SEQ_BOUNDS, SEQ_CASES, discrepancy=0.0, n_draws=0)
    assert fit.chi2_scatter_only / fit.dof > 20 and bare.chi2 / bare.dof > 20
    assert fit.chi2 / fit.dof < 2
    assert abs(np.log10(fit.estimate[SEQ_NAME] / SEQ_TRUE)) < 0.05
    assert (fit.cases.discrepancy == 0.03).all() and np.allclose(fit.cases.sigma / fit.cases.prediction,
                                                                 np.hypot(fit.cases.scatter, 0.03))


def poisson_exits(rng, n, rate, burst=1):
    """n exit times of a steady flow: Poisson events of ``burst`` particles each."""
    events = np.cumsum(rng.exponential(burst / rate, int(np.ceil(n / burst))))
    return np.repeat(events, burst)[:n]


@pytest.mark.parametrize("burst", [1, 3])
def test_the_window_length_gives_the_requested_relative_error(burst):
    """Exits measured once give c^2 (1 for Poisson exits, about the burst size for bursts); the
    window it sets has the requested relative error over repeated flows."""
    rng = np.random.default_rng(burst)
    n, eps = 8750, 0.03
    probe = poisson_exits(rng, n, 150.0, burst)
    first = cal.window_flux(probe, np.ones(n), n, 0.05, 0.6)
    assert first["c2"] == pytest.approx(burst, rel=0.3)
    w = cal.window_length(first["c2"], eps, n)
    expected = np.sqrt(first["c2"] / (w * n))
    need = first["c2"] / eps ** 2 / n  # the window's fraction of the fill, rounded up to 0.05
    assert expected <= eps and need <= w < need + 0.05 + 1e-9
    fluxes = [cal.window_flux(poisson_exits(rng, n, 150.0, burst), np.ones(n), n, 0.05, 0.05 + w)["flux"]
              for _ in range(300)]
    rel = np.std(fluxes) / np.mean(fluxes)
    assert 0.7 * expected < rel < 1.2 * eps and np.mean(fluxes) == pytest.approx(150.0, rel=0.01)


def test_the_window_takes_stops_and_release_wakes_off_the_clock():
    """A jam standing 5 s, freed by a tap that shakes 20 disks out at once: the window's flux is
    the flow's rate, where the clock alone gives half of it; a run that jams for good inside the
    window gives an upper bound, never a flux."""
    rng = np.random.default_rng(0)
    n, rate = 2000, 100.0
    flow = poisson_exits(rng, n, rate)
    jam, tap = float(flow[499]), float(flow[499]) + 5.0
    t = np.concatenate([flow[:500], tap + np.linspace(0.01, 0.1, 20), flow[500:] + 5.1])[:n]
    w = cal.window_flux(t, np.ones(n), n, 0.05, 0.5, jam_time=[jam], restart_time=[0.0, tap], wake=0.5)
    naive = cal.window_flux(t, np.ones(n), n, 0.05, 0.5)
    assert w["complete"] and w["flux"] == pytest.approx(rate, rel=0.08)
    assert naive["flux"] < 0.75 * rate
    # jammed for good at 30 % of the fill, standing 10 s until the release rule gave up
    stuck = t[:600]
    b = cal.window_flux(stuck, np.ones(600), n, 0.05, 0.5, jam_time=[jam, stuck[-1]], restart_time=[0.0, tap],
                        wake=0.5, end_time=float(stuck[-1]) + 10.0)
    assert not b["complete"] and np.isnan(b["flux"]) and b["bound"] < 0.5 * rate


def test_a_run_stops_once_its_window_is_out():
    """time.stop_after_fraction: the run stops (status max_time, censored) at the check where
    that part of the fill has left, and not before."""
    from hopper_sim.scene import config as scene_config
    from hopper_sim.scene.flow_rules import STOP, DischargeRules, FlowMonitor

    cfg = scene_config.resolve({"time": {"stop_after_fraction": 0.25}})
    j = cfg["jam"]
    rules = DischargeRules(cfg, 1000, FlowMonitor(j["window"], j["speed"], j["max_failed_kicks"]))
    exits = []
    for k in range(1, 400):
        exits.append(0.01 * k)
        rules.monitor.exits(0.01 * k)
        v = rules.after_check(0.01 * k, exits, 1, 1000 - k, 0.3, lambda: 0.0)
        if v.action == STOP:
            break
    assert len(exits) == 250 and v.status == "max_time"
    plain = scene_config.resolve({})
    assert "stop_after_fraction" not in plain["time"]  # unset: no key, the scene's identity kept


SEQ_CFG = {"preset": {"name": "t"}, "calibration": {
    "scene": {"container": {"width": 0.10, "height": 0.20}, "particles": {"count": 60}},
    "model": {"particles": {"shape": "disk"}, "material": {"model": "elastic"},
              "plates": {"load": 0.0, "friction": 0.5}},
    "parameters": {"friction.particle": None, "plates.wedge": [0.002, 0.05]},
    "design": {"method": "sequential", "initial": [0.006, 0.02], "rounds": 3, "per_round": [2, 1]},
    "seeds": 1, "angles": [15, 60], "openings": [0.029, 0.045], "checks": [{"angle": 0, "opening": 0.029}]}}


def test_the_sequential_rounds_are_campaign_runs_windowed_at_small_openings():
    files = campaign.calibration_run_files(SEQ_CFG)
    assert len(files) == 2 * 4  # round 0: two values x 4 fitted cases, one seed; the check waits
    for sc in files.values():
        small = sc["hopper"]["opening"] < 0.035
        assert sc["time"].get("stop_after_fraction") == (0.25 if small else None)
        assert sc["plates"]["load"] == 0.0 and sc["plates"]["wedge"] in (0.006, 0.02)
    proposal = {"points": [0.01], "seeds": {"60/0.045": 2}, "window_length": 0.3}
    nxt = campaign.sequential_round_files(SEQ_CFG, 1, proposal)
    assert len(nxt) == 5 and not set(nxt) & set(files)
    assert {sc["time"].get("stop_after_fraction") for sc in nxt.values()} == {0.35, None}
    done = {"done": True, "estimate": 0.011, "window_length": 0.3}
    listing = pd.DataFrame(campaign.sequential_listing(SEQ_CFG, [proposal, done]))
    assert len(listing) == 13 and sorted(listing["round"].unique()) == [0, 1] and set(listing.role) == {"fit"}
    assert listing.window_start.isna().sum() == 2 * 2 + 3  # the 4.5 cm runs
    # once a proposal ends the design, the check runs once, at its estimate, with its window
    checks = campaign.sequential_check_files(SEQ_CFG, [proposal, done])
    assert campaign.sequential_check_files(SEQ_CFG, [proposal]) == {}
    (check,) = checks.values()
    assert check["hopper"]["angle"] == 0 and check["plates"]["wedge"] == 0.011
    assert check["time"]["stop_after_fraction"] == 0.35
    final = pd.DataFrame(campaign.sequential_listing(SEQ_CFG, [proposal, done], checks=True))
    assert len(final) == 14 and final[final.role == "check"].path.tolist() == list(checks)
    cost = campaign.calibration_cost(SEQ_CFG)
    assert cost["points"] == 5 and cost["runs"] == 21 and cost["round0_runs"] == 8 and cost["check_runs"] == 1


def test_the_full_size_sequential_design_fits_the_budget():
    """config/calibrate_sequential.yaml on config/thesis.yaml: the measured friction fixed, the
    wedge alone free on a log scale, at most 12 core-hours at the measured throughput."""
    from pathlib import Path

    import yaml
    from snakemake.utils import update_config

    root = Path(__file__).resolve().parents[1]
    cfg = yaml.safe_load((root / "config" / "thesis.yaml").read_text())
    update_config(cfg, yaml.safe_load((root / "config" / "calibrate_sequential.yaml").read_text()))
    assert campaign.free_parameters(cfg["calibration"]) == {"plates.wedge": [0.002, 0.05]}
    files = campaign.calibration_run_files(cfg)
    measured = thesis_values()["apparatus"]["friction_measured"]
    for sc in files.values():
        assert sc["particles"]["count"] == 8750 and sc["container"]["width"] == 0.43
        assert measured[0] <= sc["friction"]["particle"] <= measured[1]
        assert sc["particles"]["shape"] == "disk" and sc["plates"]["load"] == 0.0
    cost = campaign.calibration_cost(cfg)
    assert cost["core_hours"] <= 12.0 and cost["runs"] == 21
    assert all(p.startswith("results/thesis_sequential/") for p in files)


def seq_bad(**over):
    c = {**SEQ_CFG["calibration"], **over}
    return {**SEQ_CFG, "calibration": c}


@pytest.mark.parametrize("over, message", [
    (dict(parameters={"plates.wedge": [0.0, 0.05]}),
     r"calibration.parameters.plates.wedge = \[0, 0.05\]: on a log scale .* allowed only 0 < low < high"),
    (dict(parameters={"friction.particle": [-0.1, 0.9]}, design={"points": 5}),
     r"calibration.parameters.friction.particle = \[-0.1, 0.9\]: .* allowed 0 <= low < high"),
    (dict(design={"method": "sequential", "initial": []}), r"calibration.design.initial = \[\]: .* allowed two values"),
    (dict(design={"method": "sequential", "initial": [0.001, 0.02]}), r"calibration.design.initial has 0.001 outside"),
    (dict(design={"points": 0}, parameters={"friction.particle": [0.2, 0.9]}),
     r"calibration.design.points = 0: .* allowed 3 or more"),
    (dict(seeds=0), r"calibration.seeds = 0: every case needs runs"),
    (dict(seeds=[]), r"calibration.seeds = \[\]: every case needs runs"),
    (dict(openings=[]), r"calibration.openings is empty: allowed a list of one opening or more"),
    (dict(angles=[30]), r"the experiment gives no value at angle 30, opening 0.029 .* put others in calibration.checks"),
    (dict(observable="steady_rate"), r"calibration.observable = steady_rate: .* allowed flowing_time or empty_time"),
])
def test_bad_calibration_input_is_one_line_naming_the_key(over, message):
    from hopper_sim.errors import ParameterError

    with pytest.raises(ParameterError, match=message) as err:
        campaign.calibration_run_files(seq_bad(**over))
    assert "\n" not in str(err.value)


def full_size_sequential_cfg():
    from pathlib import Path

    import yaml
    from snakemake.utils import update_config

    root = Path(__file__).resolve().parents[1]
    cfg = yaml.safe_load((root / "config" / "thesis.yaml").read_text())
    update_config(cfg, yaml.safe_load((root / "config" / "calibrate_sequential.yaml").read_text()))
    return cfg


@pytest.mark.parametrize("c2, length", [(1.2, 0.2), (3.0, 0.4)])
def test_the_next_round_sizes_windows_before_seeds_and_keeps_the_budget(c2, length):
    """Round 0's windows measured c^2: the next window is long enough for 3 %, so every case
    runs one seed; the plan stays within the budget; the last round is done."""
    cfg = full_size_sequential_cfg()
    rng = np.random.default_rng(2)
    obs = seq_runs([0.006, 0.02], rng)
    obs["c2"] = np.where(obs.opening < 0.035, c2, np.nan)
    fit = cal.fit_sequential(obs, SEQ_NAME, SEQ_BOUNDS, SEQ_CASES, n_draws=100)
    nxt = campaign.next_round(cfg, 0, fit, [])
    assert not nxt["done"] and len(nxt["points"]) == 2 and nxt["window_length"] == pytest.approx(length)
    assert all(SEQ_BOUNDS[0] <= v <= SEQ_BOUNDS[1] for v in nxt["points"])
    assert set(nxt["seeds"].values()) == {1} and nxt["planned_core_hours"] <= 12.0
    # a whole-discharge case whose seeds differ by 5 % gets more of them, within the budget
    noisy = pd.concat([obs, obs[(obs.angle == 15.0) & (obs.opening == 0.045)].assign(
        seed=1, flux=lambda d: d.flux * 1.07)], ignore_index=True)
    fit2 = cal.fit_sequential(noisy, SEQ_NAME, SEQ_BOUNDS, SEQ_CASES, n_draws=100)
    nxt2 = campaign.next_round(cfg, 0, fit2, [])
    assert nxt2["seeds"]["15/0.045"] == 3 and nxt2["seeds"]["60/0.045"] == 1
    assert nxt2["planned_core_hours"] <= 12.0
    # a budget the extra seeds would pass: cut to one seed before any point is dropped
    tight = dict(cfg, calibration=dict(cfg["calibration"], design=dict(cfg["calibration"]["design"],
                                                                       budget_core_hours=nxt["planned_core_hours"] + 0.01)))
    cut = campaign.next_round(tight, 0, fit2, [])
    assert set(cut["seeds"].values()) == {1} and len(cut["points"]) == 2
    last = campaign.next_round(cfg, 2, fit, [nxt, dict(nxt, points=[0.01])])
    assert last["done"] and last["points"] == [] and "3 rounds run" in last["reason"]


def test_the_reports_fidelity_section_describes_a_sequential_fit(tmp_path):
    from hopper_sim.report import fidelity_section

    obs = seq_runs([0.004, 0.008, 0.016, 0.03], np.random.default_rng(4))
    fits = {"all": cal.fit_sequential(obs, SEQ_NAME, SEQ_BOUNDS, SEQ_CASES, n_draws=30)}
    paths = [tmp_path / f"{n}.csv" for n in ("calibration", "calibration_points", "calibration_fidelity")]
    cal.parameter_table(fits).to_csv(paths[0], index=False)
    cal.point_table(fits).to_csv(paths[1], index=False)
    cal.fidelity_table(fits["all"]).to_csv(paths[2], index=False)
    text = "\n".join(fidelity_section([str(p) for p in paths]))
    assert "docs/calibration.md" in text and "model-discrepancy term of 0.03" in text
    assert "Gaussian-process" not in text and "plates.wedge" in text
