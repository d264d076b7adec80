"""Survival of flow intervals between jams (thesis eq. 4.1: P_s(t) = exp(-t / tau)).

Kaplan-Meier with right-censoring and its 95 % band from scipy.stats.ecdf; the exponential
tau by maximum likelihood with the exact chi-square interval for r jams in total flow time T:
[2T / chi2_0.975(2r + 2), 2T / chi2_0.025(2r)] (upper bound infinite when r = 0); and tau
against the opening with the dimensional law tau = (d/g)^(1/2) [(D - kd)/d]^alpha (eq. 4.5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats
from ..thesis import STANDARD_GRAVITY as G


@dataclass
class KaplanMeier:
    time: np.ndarray
    survival: np.ndarray
    low: np.ndarray
    high: np.ndarray


def kaplan_meier(duration, observed, level=0.95) -> KaplanMeier:
    duration = np.asarray(duration, float)
    observed = np.asarray(observed, bool)
    data = stats.CensoredData.right_censored(duration, ~observed)
    res = stats.ecdf(data)
    ci = res.sf.confidence_interval(level, method="log-log")
    return KaplanMeier(res.sf.quantiles, res.sf.probabilities, ci.low.probabilities, ci.high.probabilities)


@dataclass
class ExponentialTau:
    tau: float
    low: float
    high: float
    jams: int
    flow_time: float


def exponential_tau(duration, observed, level=0.95) -> ExponentialTau:
    duration = np.asarray(duration, float)
    r = int(np.count_nonzero(observed))
    total = float(duration.sum())
    a = 1 - level
    low = 2 * total / stats.chi2.ppf(1 - a / 2, 2 * r + 2)
    high = 2 * total / stats.chi2.ppf(a / 2, 2 * r) if r > 0 else np.inf
    return ExponentialTau(total / r if r else np.inf, low, high, r, total)


@dataclass
class TauLaw:
    alpha: float
    alpha_ci: tuple
    prefactor: float   # multiplies (d/g)^(1/2); 1 in eq. 4.5 as written
    n: int


def fit_tau_law(opening, tau, kd, d, level=0.95) -> TauLaw:
    """log(tau / sqrt(d/g)) = log(A) + alpha log((D - kd)/d), least squares (scipy.stats.linregress)."""
    opening, tau = np.asarray(opening, float), np.asarray(tau, float)
    ok = np.isfinite(tau) & (tau > 0) & (opening > kd)
    if ok.sum() < 3:
        raise ValueError(f"the tau law needs at least 3 finite tau with D > kd, got {int(ok.sum())}")
    x = np.log((opening[ok] - kd) / d)
    y = np.log(tau[ok] / np.sqrt(d / G))
    res = stats.linregress(x, y)
    tq = stats.t.ppf(0.5 + level / 2, ok.sum() - 2)
    return TauLaw(res.slope, (res.slope - tq * res.stderr, res.slope + tq * res.stderr),
                  float(np.exp(res.intercept)), int(ok.sum()))
