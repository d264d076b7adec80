"""Avalanche sizes: the particles discharged between consecutive jams, per case.

An avalanche runs from a restart (t = 0, or the kick or tap after which particles left again)
to the next jam, and its size is the number of exits in it (``tables.flow_intervals``, column
``particles``); the last avalanche of a run that emptied or reached its maximum time is
right-censored: the supply, or the time, ran out before a jam. The distribution is shown as
Kaplan-Meier's complementary cumulative P(S > s) (censoring handled, scipy.stats.ecdf), and its
tail, the sizes at or above the case's median observed size s_min, is fitted by maximum
likelihood as geometric (a constant clog chance per particle): P(S > s | S >= s_min) =
q^(s - s_min + 1), q = m / (1 + m), m the mean excess over s_min, with a profile-likelihood
interval. Censored avalanches below s_min say nothing about the tail and are left out of its fit.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .flow_laws import constant_mean, pool_cases
from .survival import kaplan_meier

CASE = ["angle", "opening", "model"]
TAIL_QUANTILE = 0.5  # the tail starts at this quantile of a case's observed sizes


def tail_fit(size, observed, level=0.95) -> dict:
    """The geometric tail above the median observed size: s_min, its size count, the mean excess m
    with its interval, and P(S >= s_min) from Kaplan-Meier (where the fitted line is anchored)."""
    size, observed = np.asarray(size, float), np.asarray(observed, bool)
    if not observed.any():
        return dict(s_min=np.nan, tail_size=0, tail_jams=0, mean_excess=np.inf, mean_excess_lo=np.nan,
                    mean_excess_hi=np.inf, anchor=np.nan)
    s_min = float(np.floor(np.quantile(size[observed], TAIL_QUANTILE)))
    tail = size >= s_min
    m, lo, hi = constant_mean(pool_cases(np.zeros(tail.sum()), size[tail] - s_min, observed[tail],
                                         "count"), level)
    km = kaplan_meier(size, observed)
    below = km.time < s_min  # P(S >= s_min) = P(S > s) for the largest s below s_min
    anchor = float(km.survival[below][-1]) if below.any() else 1.0
    return dict(s_min=s_min, tail_size=int(tail.sum()), tail_jams=int(observed[tail].sum()),
                mean_excess=m, mean_excess_lo=lo, mean_excess_hi=hi, anchor=anchor)


def avalanche_tables(intervals: pd.DataFrame, level=0.95):
    """(Kaplan-Meier curves of avalanche sizes per case, the tail fit per case)."""
    curves, tails = [], []
    if len(intervals):
        for key, g in intervals.groupby(CASE):
            case = dict(zip(CASE, key))
            observed = g.observed.astype(bool).to_numpy()
            if observed.any():
                km = kaplan_meier(g.particles, observed, level)
                curves.append(pd.DataFrame(dict(**case, size=km.time, survival=km.survival,
                                                low=km.low, high=km.high)))
            tails.append(dict(**case, avalanches=len(g), jams=int(observed.sum()),
                              mean_size=g.particles.sum() / observed.sum() if observed.any() else np.inf,
                              **tail_fit(g.particles, observed, level)))
    curve = pd.concat(curves, ignore_index=True) if curves else pd.DataFrame(
        columns=CASE + ["size", "survival", "low", "high"])
    tail = pd.DataFrame(tails, columns=CASE + ["avalanches", "jams", "mean_size", "s_min", "tail_size",
                                               "tail_jams", "mean_excess", "mean_excess_lo",
                                               "mean_excess_hi", "anchor"])
    return curve, tail


def tail_line(row, sizes):
    """The fitted P(S > s) for s >= s_min: anchor * q^(s - s_min + 1)."""
    q = row.mean_excess / (1 + row.mean_excess)
    return row.anchor * q ** (np.asarray(sizes, float) - row.s_min + 1)
