"""Laws for the mean flow between jams against the opening, by maximum likelihood with censoring.

The data are the pooled flow intervals of each case (one opening): each runs from a restart to
the next jam (observed) or to the end of its run (right-censored). Every case is memoryless with
its own mean mu(D), so a case enters the likelihood only through r, its number of jams, and its
total over all intervals, observed and censored alike:

- ``time`` (flow time between jams, the thesis' tau): exponential survival P(t > x) = exp(-x/mu),
  log L = -r log mu - T / mu;
- ``count`` (particles discharged between jams, <s>): geometric, a constant chance of a clog
  after each particle, P(s >= n) = (mu / (1 + mu))^n, log L = S log mu - (r + S) log(1 + mu).

Two laws for mu(D), both with log mu linear in their coefficients once a shape is fixed, so the
log-likelihood is concave in them and scipy's trust-region Newton finds the maximum reliably:

- ``power`` (thesis eq. 4.5): mu = A s0 ((D - kd)/d)^alpha, s0 = (d/g)^(1/2) for time and 1 for
  counts; kd is the Beverloo fit's, as in the thesis, and not a parameter here;
- ``exponential`` (Thomas & Durian 2015): mu = mu0 exp(C (D/d)^k), k = 2 (the dimension) fixed,
  or free (profiled on a bounded range).

Intervals are profile-likelihood intervals: the values v of a parameter with
2 [log L_max - max log L(v, others)] <= chi2_1(level); an end the data do not bound within the
search is infinite (for a free k: the end of its search range; with k free only k has one). Models are compared by AIC (kd
is not counted: it comes from the rates) and, for k free against k = 2 (nested), by the
likelihood ratio. (As k -> 0 with C k fixed, exp(C (D/d)^k) tends to a power of D/d: a free k
near the lower end of its range says the data look like a power law.)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import pandas as pd
from scipy import optimize, stats

from ..thesis import STANDARD_GRAVITY as G

FAMILIES = ("time", "count")
K_RANGE = (0.25, 8.0)  # where a free exponent k is searched for


@dataclass
class Cases:
    """One row per opening: jams r and the total (flow time or particles) over all intervals."""
    opening: np.ndarray
    jams: np.ndarray
    total: np.ndarray
    family: str


def pool_cases(opening, amount, observed, family) -> Cases:
    """Pool intervals (opening, duration or size, ended in a jam?) by opening."""
    if family not in FAMILIES:
        raise ValueError(f"family = {family!r} is not known; allowed: {', '.join(FAMILIES)}")
    df = pd.DataFrame(dict(opening=np.asarray(opening, float), amount=np.asarray(amount, float),
                           observed=np.asarray(observed, bool)))
    if (df.amount < 0).any() or not np.isfinite(df.amount).all():
        raise ValueError("interval lengths must be finite and non-negative")
    g = df.groupby("opening").agg(jams=("observed", "sum"), total=("amount", "sum")).reset_index()
    return Cases(g.opening.to_numpy(), g.jams.to_numpy(float), g.total.to_numpy(float), family)


# The per-case log-likelihood in eta = log mu, with its first two derivatives ----------------
def _case_terms(eta, cases):
    r, t = cases.jams, cases.total
    if cases.family == "time":
        e = np.exp(np.minimum(-eta, 300.0))  # mu below e^-300 s: as good as zero, and finite
        return -r * eta - t * e, -r + t * e, -t * e
    sig = 0.5 * (1 + np.tanh(eta / 2))  # e^eta / (1 + e^eta) without overflow
    return t * eta - (r + t) * np.logaddexp(0.0, eta), t - (r + t) * sig, -(r + t) * sig * (1 - sig)


def _glm_max(design, offset, cases, start=None):
    """max over beta of log L with eta = offset + design @ beta: (beta, log L, Hessian)."""
    p = design.shape[1]
    if p == 0:
        ll, _, _ = _case_terms(offset, cases)
        return np.zeros(0), float(ll.sum()), np.zeros((0, 0))

    def neg(beta):
        ll, d1, d2 = _case_terms(offset + design @ beta, cases)
        return -ll.sum(), -design.T @ d1, -(design.T * d2) @ design

    if start is None:  # least squares on each case's own log mean (half a jam where none)
        own = np.log(np.maximum(cases.total, 0.5) / np.maximum(cases.jams, 0.5)) - offset
        start = np.linalg.lstsq(design, own, rcond=None)[0]
    res = optimize.minimize(lambda b: neg(b)[0], start, jac=lambda b: neg(b)[1],
                            hess=lambda b: neg(b)[2], method="trust-exact",
                            options=dict(gtol=1e-9, maxiter=500))
    value, grad, hess = neg(res.x)
    scale = 1 + np.abs(value)
    if not np.all(np.isfinite(res.x)) or np.max(np.abs(grad)) > 1e-5 * scale:
        raise ValueError("the likelihood has no finite maximum for these data (too few jams, or "
                         "jams at one opening only)")
    return res.x, -value, hess


# Laws: log mu = offset + design @ beta for one shape (kd fixed; k fixed or given) -----------
@dataclass
class PowerLaw:
    kd: float
    d: float
    scale: float             # sqrt(d/g) for time, 1 for counts
    params: ClassVar[tuple] = ("A", "alpha")
    log_params: ClassVar[tuple] = (True, False)  # beta holds log A

    def design(self, opening, shape=None):
        u = np.log((np.asarray(opening, float) - self.kd) / self.d)
        return np.column_stack([np.ones_like(u), u]), np.full(u.shape, np.log(self.scale))

    def mean(self, opening, v):
        return v["A"] * self.scale * ((np.asarray(opening, float) - self.kd) / self.d) ** v["alpha"]


@dataclass
class ExponentialLaw:
    d: float
    params: ClassVar[tuple] = ("mu0", "C")
    log_params: ClassVar[tuple] = (True, False)  # beta holds log mu0

    def design(self, opening, shape):
        x = (np.asarray(opening, float) / self.d) ** shape
        return np.column_stack([np.ones_like(x), x]), np.zeros_like(x)

    def mean(self, opening, v):
        return v["mu0"] * np.exp(v["C"] * (np.asarray(opening, float) / self.d) ** v["k"])


def power_law(kd, d, family):
    return PowerLaw(kd, d, np.sqrt(d / G) if family == "time" else 1.0)


# Fits -------------------------------------------------------------------------------------
@dataclass
class LawFit:
    law: str                 # "power", "exponential k=2", "exponential k free"
    family: str
    values: dict             # reported parameter -> estimate
    intervals: dict          # reported parameter -> (low, high), profile likelihood
    loglik: float
    n_params: int
    n_cases: int
    jams: int
    level: float
    fixed: dict = field(default_factory=dict)  # kd, d, k when fixed

    @property
    def aic(self):
        return 2 * self.n_params - 2 * self.loglik


def _profile_interval(profile, v_hat, ll_hat, step, level, bounds=(-np.inf, np.inf)):
    """Where 2 (ll_hat - profile(v)) = chi2_1(level) on each side of v_hat. An end not reached
    by stepping outward (doubling the step) is the finite bound searched to (K_RANGE for k:
    the data do not bound it there), else infinite."""
    crit = stats.chi2.ppf(level, 1)

    def excess(v):
        try:
            value = 2 * (ll_hat - profile(v)) - crit
        except ValueError:  # no maximum with this value: the data reject it outright
            value = np.inf
        return value if np.isfinite(value) else 1e6

    ends = []
    for sign, bound in ((-1, bounds[0]), (1, bounds[1])):
        inner, end = v_hat, bound
        for m in range(40):
            v = v_hat + sign * step * 2.0 ** m
            if sign * (v - bound) >= 0:
                v = bound
            if excess(v) > 0:
                if excess(inner) >= 0:  # the maximum found at inner fell short: end there
                    end = inner
                    break
                end = optimize.brentq(excess, inner, v, xtol=1e-4 * step)  # ends to 1e-4 of a standard error
                break
            if v == bound:
                break
            inner = v
        ends.append(end)
    return ends[0], ends[1]


def _step(hess, j):
    """A Wald standard error from the observed information: the first step of the search."""
    try:
        cov = np.linalg.inv(hess)
        se = float(np.sqrt(cov[j, j]))
    except np.linalg.LinAlgError:
        se = np.nan
    return se if np.isfinite(se) and se > 0 else 0.1


def _report(law, beta, intervals):
    values, ci = {}, {}
    for name, is_log, b, (lo, hi) in zip(law.params, law.log_params, beta, intervals):
        values[name] = float(np.exp(b)) if is_log else float(b)
        ci[name] = (float(np.exp(lo)), float(np.exp(hi))) if is_log else (float(lo), float(hi))
    return values, ci


def _fit_fixed_shape(law, cases, shape, level):
    """beta's MLE and the profile interval of each entry, for one shape."""
    design, offset = law.design(cases.opening, shape)
    beta, ll, hess = _glm_max(design, offset, cases)
    intervals = []
    for j in range(len(beta)):
        others = np.delete(design, j, axis=1)
        start = np.delete(beta, j)

        def profile(v, j=j, others=others, start=start):
            return _glm_max(others, offset + v * design[:, j], cases, start)[1]

        intervals.append(_profile_interval(profile, beta[j], ll, _step(hess, j), level))
    return beta, ll, intervals


def _check_cases(cases, min_cases):
    if len(cases.opening) < min_cases:
        raise ValueError(f"needs at least {min_cases} openings, got {len(cases.opening)}")
    if np.count_nonzero(cases.jams) < 2:
        raise ValueError(f"needs jams at two openings or more, got {np.count_nonzero(cases.jams)}")


def fit_power(cases: Cases, kd, d, level=0.95) -> LawFit:
    """mu = A s0 ((D - kd)/d)^alpha; openings at or below kd cannot enter and are left out."""
    keep = cases.opening > kd
    sub = Cases(cases.opening[keep], cases.jams[keep], cases.total[keep], cases.family)
    _check_cases(sub, 3)
    law = power_law(kd, d, cases.family)
    beta, ll, ci = _fit_fixed_shape(law, sub, None, level)
    values, intervals = _report(law, beta, ci)
    return LawFit("power", cases.family, values, intervals, ll, 2, len(sub.opening), int(sub.jams.sum()),
                  level, dict(kd=kd, d=d))


def fit_exponential(cases: Cases, d, k=2.0, level=0.95) -> LawFit:
    """mu = mu0 exp(C (D/d)^k); k a number (fixed) or None (free, searched within K_RANGE; then
    only k has an interval, mu0 and C are its best values at k's estimate)."""
    law = ExponentialLaw(d)
    if k is not None:
        _check_cases(cases, 3)
        beta, ll, ci = _fit_fixed_shape(law, cases, k, level)
        values, intervals = _report(law, beta, ci)
        values["k"], intervals["k"] = float(k), (float(k), float(k))
        return LawFit(f"exponential k={k:g}", cases.family, values, intervals, ll, 2, len(cases.opening),
                      int(cases.jams.sum()), level, dict(d=d, k=k))
    _check_cases(cases, 4)

    def best_at(shape):
        """max log L at exponent k = shape."""
        design, offset = law.design(cases.opening, shape)
        return _glm_max(design, offset, cases)

    beta, ll, _, k_hat = _max_over_k(best_at)
    # With k free, mu0 and C trade off against k over orders of magnitude: only k gets an
    # interval (its profile is one fit per point; mu0's and C's would need a search over k each).
    values, ci = _report(law, beta, [(np.nan, np.nan)] * 2)
    values["k"] = k_hat

    def profile_k(shape):
        return best_at(shape)[1]

    ci["k"] = _profile_interval(profile_k, k_hat, ll, 0.1 * k_hat, level, K_RANGE)
    return LawFit("exponential k free", cases.family, values, ci, ll, 3, len(cases.opening),
                  int(cases.jams.sum()), level, dict(d=d))


def _max_over_k(best_at):
    """The maximum over the exponent k within K_RANGE: a grid first (the profile over k can
    have more than one bump on a wide range), then a bounded search between its neighbours."""
    def neg(shape):
        try:
            return -best_at(shape)[1]
        except ValueError:
            return np.inf

    grid = np.geomspace(*K_RANGE, 17)
    vals = np.array([neg(s) for s in grid])
    if not np.isfinite(vals).any():
        raise ValueError("the likelihood has no finite maximum for any k")
    i = int(np.argmin(vals))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    k = float(optimize.minimize_scalar(neg, bounds=(lo, hi), method="bounded",
                                       options=dict(xatol=1e-6 * hi)).x)
    beta, ll, hess = best_at(k)
    return beta, ll, hess, k


def law_mean(fit: LawFit, opening):
    """The fitted mean (s, or particles) at the given openings."""
    return mean_of(fit.law, fit.family, fit.values, fit.fixed, opening)


def mean_of(law, family, values, fixed, opening):
    """A law's mean at the given openings from its reported values (a row of a laws table):
    ``law`` "power" needs A, alpha and fixed kd, d; the exponential ones mu0, C, k and d."""
    if law == "power":
        return power_law(fixed["kd"], fixed["d"], family).mean(opening, values)
    return ExponentialLaw(fixed["d"]).mean(opening, values)


def compare(fits) -> pd.DataFrame:
    """AIC, its difference from the best, Akaike weights; and the likelihood ratio of k free
    against k = 2 (nested: one parameter more) where both were fitted."""
    fits = [f for f in fits if f is not None]
    if not fits:
        return pd.DataFrame(columns=["law", "loglik", "n_params", "aic", "delta_aic", "weight",
                                     "lr_statistic", "lr_p_value"])
    aic = np.array([f.aic for f in fits])
    rel = np.exp(-(aic - aic.min()) / 2)
    out = pd.DataFrame(dict(law=[f.law for f in fits], loglik=[f.loglik for f in fits],
                            n_params=[f.n_params for f in fits], aic=aic, delta_aic=aic - aic.min(),
                            weight=rel / rel.sum(), lr_statistic=np.nan, lr_p_value=np.nan))
    by = {f.law: f for f in fits}
    if "exponential k free" in by and "exponential k=2" in by:
        lam = max(0.0, 2 * (by["exponential k free"].loglik - by["exponential k=2"].loglik))
        row = out.law == "exponential k free"
        out.loc[row, "lr_statistic"] = lam
        out.loc[row, "lr_p_value"] = stats.chi2.sf(lam, 1)
    return out


def constant_mean(cases: Cases, level=0.95):
    """One mean for all the given intervals (one case): (estimate, low, high), the interval by
    profile likelihood; (inf, low, inf) when none ended in a jam."""
    r, total = float(cases.jams.sum()), float(cases.total.sum())
    pooled = Cases(np.zeros(1), np.array([r]), np.array([total]), cases.family)
    if r == 0:  # the likelihood grows without bound: only a lower end
        crit = stats.chi2.ppf(level, 1)
        low = optimize.brentq(lambda eta: 2 * -_case_terms(np.array([eta]), pooled)[0][0] - crit,
                              -300.0, 300.0) if total > 0 else 0.0
        return np.inf, float(np.exp(low)), np.inf
    if total == 0:
        return 0.0, 0.0, np.nan
    design, offset = np.ones((1, 1)), np.zeros(1)
    beta, ll, hess = _glm_max(design, offset, pooled)
    lo, hi = _profile_interval(lambda v: _glm_max(design[:, :0], offset + v, pooled)[1], beta[0], ll,
                               _step(hess, 0), level)
    return float(np.exp(beta[0])), float(np.exp(lo)), float(np.exp(hi))
