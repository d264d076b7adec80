"""Maximum-likelihood laws of tau(D) and <s>(D) on synthetic censored data with known parameters."""

import numpy as np
import pytest
from scipy import stats

from hopper_sim.analysis.flow_laws import (compare, fit_exponential, fit_power, law_mean, pool_cases,
                                           power_law)

D_GRAIN, KD = 0.006, 0.009
OPENINGS = np.linspace(0.020, 0.035, 6)
RUNS_PER_CASE = 5


def coverage_bounds(n, level=0.95, chance=1e-3):
    """Hits out of n that a correct interval falls outside with probability at most ``chance``
    (two-sided), for each of the two parameters checked (hence chance / 4 per tail)."""
    return stats.binom.ppf(chance / 4, n, level), stats.binom.isf(chance / 4, n, level)


def time_intervals(rng, mean, runs, length):
    """Flow intervals of ``runs`` runs of ``length`` s each: exponential gaps between jams, the
    last one of a run cut by its end (censored)."""
    duration, observed = [], []
    for _ in range(runs):
        gaps = rng.exponential(mean, int(3 * length / mean) + 20)
        ends = np.cumsum(gaps)
        k = int(np.searchsorted(ends, length))
        duration += list(gaps[:k]) + [length - (ends[k - 1] if k else 0.0)]
        observed += [True] * k + [False]
    return duration, observed


def count_intervals(rng, mean, runs, supply):
    """Avalanches of ``runs`` runs with ``supply`` particles each: geometric sizes (a clog after
    each particle with probability 1/(1 + mean)), the last cut by the supply running out."""
    size, observed = [], []
    for _ in range(runs):
        s = rng.geometric(1 / (1 + mean), int(3 * supply / mean) + 20) - 1  # failures before a clog
        ends = np.cumsum(s)
        k = int(np.searchsorted(ends, supply, side="right"))
        size += list(s[:k]) + [supply - (ends[k - 1] if k else 0)]
        observed += [True] * k + [False]
    return size, observed


def synthetic(rng, means, family, per_case_jams=40):
    """Pooled cases at OPENINGS: each case's runs last long enough for about ``per_case_jams``
    jams at the mean mean (so some openings jam often and others rarely)."""
    scale = np.mean(means) * per_case_jams / RUNS_PER_CASE
    opening, amount, observed = [], [], []
    for d, m in zip(OPENINGS, means):
        a, o = (time_intervals(rng, m, RUNS_PER_CASE, scale) if family == "time"
                else count_intervals(rng, m, RUNS_PER_CASE, int(round(scale))))
        opening += [d] * len(a)
        amount += a
        observed += o
    return pool_cases(opening, amount, observed, family)


POWER = dict(A=3.0, alpha=2.5)
EXPO = dict(mu0=2.0, C=0.12, k=2.0)


def power_means(family):
    return power_law(KD, D_GRAIN, family).mean(OPENINGS, POWER)


def expo_means():
    return EXPO["mu0"] * np.exp(EXPO["C"] * (OPENINGS / D_GRAIN) ** 2)


def test_exact_means_give_back_the_parameters():
    # Huge data sets: the estimates sit on the truth.
    rng = np.random.default_rng(3)
    fit = fit_power(synthetic(rng, power_means("time"), "time", 20000), KD, D_GRAIN)
    assert fit.values["A"] == pytest.approx(3.0, rel=0.03)
    assert fit.values["alpha"] == pytest.approx(2.5, abs=0.03)
    fit = fit_exponential(synthetic(rng, expo_means(), "count", 20000), D_GRAIN)
    assert fit.values["mu0"] == pytest.approx(2.0, rel=0.05)
    assert fit.values["C"] == pytest.approx(0.12, rel=0.01)
    assert law_mean(fit, OPENINGS) == pytest.approx(expo_means(), rel=0.03)


@pytest.mark.parametrize("family,law", [("time", "power"), ("count", "exponential")])
def test_profile_intervals_cover_at_their_nominal_rate(family, law):
    rng = np.random.default_rng(11 if law == "power" else 12)
    n, hits = 200, np.zeros(2)
    for _ in range(n):
        if law == "power":
            fit = fit_power(synthetic(rng, power_means(family), family), KD, D_GRAIN)
            truth = POWER
        else:
            fit = fit_exponential(synthetic(rng, expo_means(), family), D_GRAIN)
            truth = EXPO
        for j, name in enumerate(fit.intervals if law == "power" else ("mu0", "C")):
            lo, hi = fit.intervals[name]
            hits[j] += lo <= truth[name] <= hi
    lo, hi = coverage_bounds(n)
    assert np.all((hits >= lo) & (hits <= hi)), (hits, lo, hi)


def test_free_k_recovers_the_dimension_and_the_likelihood_ratio_accepts_it():
    rng = np.random.default_rng(5)
    cases = synthetic(rng, expo_means(), "time", 400)
    free = fit_exponential(cases, D_GRAIN, k=None)
    fixed = fit_exponential(cases, D_GRAIN, k=2.0)
    lo, hi = free.intervals["k"]
    assert lo < 2.0 < hi and free.values["k"] == pytest.approx(2.0, abs=0.4)
    table = compare([fit_power(cases, KD, D_GRAIN), fixed, free])
    row = table[table.law == "exponential k free"].iloc[0]
    assert row.lr_p_value > 0.01  # k = 2 is the truth
    assert table.set_index("law").delta_aic["exponential k=2"] == 0.0  # it beats the power law
    assert table.weight.sum() == pytest.approx(1.0)


def test_a_power_law_is_preferred_on_power_law_data():
    rng = np.random.default_rng(6)
    cases = synthetic(rng, power_means("count"), "count", 400)
    table = compare([fit_power(cases, KD, D_GRAIN), fit_exponential(cases, D_GRAIN)]).set_index("law")
    assert table.delta_aic["power"] == 0.0 and table.delta_aic["exponential k=2"] > 10


def test_no_jams_or_too_few_openings_are_refused_with_a_reason():
    none = pool_cases(OPENINGS, np.ones(6), np.zeros(6, bool), "time")
    with pytest.raises(ValueError, match="jams at two openings"):
        fit_power(none, KD, D_GRAIN)
    two = pool_cases(OPENINGS[:2], [1.0, 2.0], [True, True], "time")
    with pytest.raises(ValueError, match="at least 3 openings"):
        fit_exponential(two, D_GRAIN)
    with pytest.raises(ValueError, match="family"):
        pool_cases([0.02], [1.0], [True], "mass")
