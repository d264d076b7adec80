"""Beverloo's law in 2D (thesis eq. 3.5): V = C g^(1/2) (D - kd)^(3/2).

Fitted as V^(2/3) = s_theta (D - kd): one intercept kd on the opening axis shared by all
angles, one slope per angle, by nonlinear least squares (scipy.optimize.least_squares), with
95 % intervals from the covariance and Student's t. Then C_theta = s_theta^(3/2) / g^(1/2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from ..thesis import STANDARD_GRAVITY as G
from ..thesis import TOTAL_MASS_G


@dataclass
class BeverlooFit:
    kd: float
    kd_ci: tuple
    slopes: dict            # angle -> slope
    slopes_ci: dict         # angle -> (lo, hi)
    n: int
    dof: int
    rmse: float

    def coefficient(self, angle, g=G):
        """C of eq. 3.5 from the slope (meaningful when V is an area rate in SI and D in m)."""
        return self.slopes[angle] ** 1.5 / np.sqrt(g)

    def coefficient_ci(self, angle, g=G):
        lo, hi = self.slopes_ci[angle]
        return (max(lo, 0.0) ** 1.5 / np.sqrt(g), hi ** 1.5 / np.sqrt(g))

    def predict(self, angle, opening):
        return self.slopes[angle] * (np.asarray(opening, float) - self.kd)


def fit_beverloo(angle, opening, rate, level=0.95) -> BeverlooFit:
    """Joint fit of rate^(2/3) = s_angle (opening - kd) over all points with a finite rate > 0."""
    angle, opening, rate = (np.asarray(a, float) for a in (angle, opening, rate))
    ok = np.isfinite(rate) & (rate > 0)
    angle, opening, y = angle[ok], opening[ok], rate[ok] ** (2.0 / 3.0)
    angles = sorted(set(angle.tolist()))
    idx = np.searchsorted(angles, angle)
    p = 1 + len(angles)
    if y.size <= p:
        raise ValueError(f"a Beverloo fit of {p} parameters needs more than {p} points, got {y.size}")
    # Start from a line per angle through the pooled data.
    s0, i0 = np.polyfit(opening, y, 1)
    x0 = np.concatenate([[-i0 / s0], np.full(len(angles), s0)])

    def resid(x):
        return x[1 + idx] * (opening - x[0]) - y

    sol = optimize.least_squares(resid, x0, method="lm")
    dof = y.size - p
    rss = float(np.sum(sol.fun**2))
    jtj = sol.jac.T @ sol.jac
    cov = np.linalg.pinv(jtj) * rss / dof
    se = np.sqrt(np.diag(cov))
    tq = stats.t.ppf(0.5 + level / 2, dof)
    kd = float(sol.x[0])
    slopes = {a: float(sol.x[1 + k]) for k, a in enumerate(angles)}
    slopes_ci = {a: (slopes[a] - tq * se[1 + k], slopes[a] + tq * se[1 + k]) for k, a in enumerate(angles)}
    return BeverlooFit(kd, (kd - tq * se[0], kd + tq * se[0]), slopes, slopes_ci, int(y.size), dof,
                       float(np.sqrt(rss / y.size)))


def empty_time_from_line(kd, slope, opening, mass=TOTAL_MASS_G):
    """Empty time of a fill of ``mass`` g on a Beverloo line flux^(2/3) = slope (D - kd)."""
    flux = (slope * (np.asarray(opening, float) - kd)) ** 1.5
    return mass / flux
