"""Avalanche counting, avalanche-size tails, and the jam probability J(D/d) with Wilson intervals."""

import numpy as np
import pandas as pd
import pytest
import xarray as xr
import yaml

from hopper_sim.analysis.avalanches import avalanche_tables, tail_fit
from hopper_sim.analysis.jam_probability import jam_probability, wilson_interval
from hopper_sim.analysis.tables import flow_intervals


def run_record(exits, jams, restarts, status, empty=np.nan, end=10.0, angle=60.0):
    """The variables of a run file that flow intervals are read from."""
    ds = xr.Dataset(dict(exit_time=("exit", np.asarray(exits, float)), jam_time=("jam", np.asarray(jams, float)),
                         restart_time=("restart", np.asarray(restarts, float)), empty_time=empty, end_time=end))
    ds.attrs.update(status=status, scene=yaml.safe_dump({"hopper": {"angle": angle}}))
    return ds


def test_every_exit_belongs_to_one_avalanche_and_the_last_is_censored():
    # Flow from 0 to a jam at 1.0 (timed at its last exit), kicked at 2.0, flowing to the empty
    # time 3.0, two more particles below the outlet leaving after it.
    exits = [0.2, 0.5, 1.0, 2.1, 2.5, 3.0, 3.2, 3.4]
    iv = flow_intervals(run_record(exits, [1.0], [0.0, 2.0], "emptied", empty=3.0, end=4.0))
    assert iv.particles.tolist() == [3, 5] and iv.observed.tolist() == [True, False]
    assert iv.particles.sum() == len(exits)
    # A flat bottom's end of flow is its empty time: a trickle after it is no avalanche.
    flat = flow_intervals(run_record(exits, [1.0], [0.0, 2.0], "emptied", empty=3.0, end=4.0, angle=0.0))
    assert flat.particles.tolist() == [3, 3]
    # A run that ends in a permanent jam has no censored avalanche; a blocked start is size 0.
    stuck = flow_intervals(run_record([0.3, 0.4], [0.0, 0.4], [0.0, 0.2], "jammed"))
    assert stuck.particles.tolist() == [0, 2] and stuck.observed.all()


def test_the_geometric_tail_fit_recovers_its_mean_and_covers():
    rng = np.random.default_rng(7)
    mean, hits, n = 40.0, 0, 200
    for _ in range(n):
        s = rng.geometric(1 / (1 + mean), 60) - 1
        supply = rng.integers(0, 400, s.size)  # independent censoring: the supply runs out first
        size, observed = np.minimum(s, supply), s < supply
        fit = tail_fit(size, observed)
        hits += fit["mean_excess_lo"] <= mean <= fit["mean_excess_hi"]  # memoryless: excess = mean
    from scipy import stats
    assert stats.binom.ppf(5e-4, n, 0.95) <= hits <= stats.binom.isf(5e-4, n, 0.95)
    big = rng.geometric(1 / (1 + mean), 20000) - 1
    assert tail_fit(big, np.ones(big.size, bool))["mean_excess"] == pytest.approx(mean, rel=0.03)


def test_avalanche_tables_per_case():
    iv = pd.DataFrame(dict(angle=60.0, opening=[0.03] * 4 + [0.04] * 2, model="plastic",
                           particles=[10, 20, 30, 5, 100, 50], observed=[1, 1, 1, 0, 0, 0]))
    curve, tail = avalanche_tables(iv)
    t = tail.set_index("opening")
    assert t.loc[0.03, "jams"] == 3 and t.loc[0.03, "mean_size"] == pytest.approx(65 / 3)
    assert np.isinf(t.loc[0.04, "mean_excess"])  # no jam: no tail
    assert set(curve.opening) == {0.03} and curve.survival.iloc[-1] < 1


def test_wilson_interval_known_values():
    # Wilson (1927), as in statsmodels' proportion_confint(method="wilson").
    assert wilson_interval(5, 10) == pytest.approx((0.236593, 0.763407), abs=1e-6)
    assert wilson_interval(0, 12) == pytest.approx((0.0, 0.242494), abs=1e-6)
    assert wilson_interval(12, 12)[1] == pytest.approx(1.0)


def test_jam_probability_counts_the_first_jam_and_leaves_undecided_runs_out():
    runs = pd.DataFrame(dict(model="plastic", angle=60.0, opening=0.018, mean_diameter=0.006, wall_time=1.0,
                             n_jams=[0, 1, 3, 0, 0], emptied=[True, True, False, True, False]))
    row = jam_probability(runs).iloc[0]
    assert (row.runs, row.jammed, row.emptied, row.undecided) == (5, 2, 2, 1)
    assert row.J == 0.5 and (row.J_lo, row.J_hi) == pytest.approx(wilson_interval(2, 4))
    assert row.D_over_d == pytest.approx(3.0) and row.wall_time == 5.0
