"""The jam probability J(D/d): the fraction of discharges whose flow stopped in a jam before the
hopper emptied, per angle and opening, with Wilson 95 % intervals.

A run counts as jammed when it recorded a jam at all (``n_jams >= 1``): the first jam is what
counts, whatever a release did after it (a scene with ``jam.release: none`` ends the run
there; one that kicks or taps goes on). The scene records jams only while the hopper is not yet
empty (a flat bottom's end of flow is not a jam), so a recorded jam came before emptying. A run that
neither jammed nor emptied (it reached ``time.max_time`` still flowing) is undecided: it is
counted and shown, but left out of J's numerator and denominator.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats


def wilson_interval(jammed: int, runs: int, level=0.95) -> tuple:
    """Wilson score interval of a binomial proportion (scipy.stats.binomtest)."""
    if runs == 0:
        return np.nan, np.nan
    ci = stats.binomtest(int(jammed), int(runs)).proportion_ci(confidence_level=level, method="wilson")
    return float(ci.low), float(ci.high)


def jam_probability(runs: pd.DataFrame, level=0.95) -> pd.DataFrame:
    """One row per (model, angle, opening) of a runs table (``tables.tables``): runs, jammed,
    emptied without a jam, undecided, J = jammed / decided and its Wilson interval, D/d against
    the runs' mean diameter, and the runs' summed wall time (s)."""
    rows = []
    for (model, angle, opening), g in runs.groupby(["model", "angle", "opening"]):
        jammed = g.n_jams >= 1
        decided = jammed | g.emptied.astype(bool)
        n, k = int(decided.sum()), int(jammed.sum())
        lo, hi = wilson_interval(k, n, level)
        rows.append(dict(model=model, angle=angle, opening=opening,
                         D_over_d=round(opening / float(g.mean_diameter.mean()), 6), runs=len(g), jammed=k,
                         emptied=int((~jammed & g.emptied.astype(bool)).sum()),
                         undecided=len(g) - n, J=k / n if n else np.nan, J_lo=lo, J_hi=hi,
                         wall_time=float(g.wall_time.sum())))
    return pd.DataFrame(rows, columns=["model", "angle", "opening", "D_over_d", "runs", "jammed",
                                       "emptied", "undecided", "J", "J_lo", "J_hi", "wall_time"])
