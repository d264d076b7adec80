"""Calibration of free contact parameters to the experiment's Beverloo lines (issue 11).

Designed runs (a seeded Latin hypercube or Sobol design over the free parameters, several seeds
per point) give the steady flux at each case (angle, opening). Per case, a Gaussian process
(scikit-learn ``GaussianProcessRegressor``) is the smooth surrogate of the flux over the
parameters: an anisotropic RBF kernel times a constant, **plus a WhiteKernel**. The white term
is the seed-to-seed scatter of one run, estimated by the likelihood from the replicates and the
design together, so the surrogate's mean is a smoothed seed average instead of an interpolation
of noisy runs (a spline or RBF interpolant of scipy would pass through every noisy run, or need
a hand-chosen smoothing). The GP also gives the scatter itself, which weights the fit.

Weights: the thesis gives no uncertainty for the experiment's lines (only kd and slopes), so each
case's residual is weighted by the seed-to-seed standard deviation of one run (the experiment is
one discharge per case, assumed to scatter as one of ours): the WhiteKernel's sd relative to the
case's mean flux, pooled over the cases (one case's replicates alone give a noisy estimate),
times the case's mean flux. The estimate minimises
sum_i ((r_i m_i(theta) - t_i) / (r_i sigma_i))^2, where m_i is the surrogate mean, t_i the
experiment's line at the case, r_i the case's box correction (``flux_ratio``: the full-size
hopper's fill / empty time over the small container's steady rate, one number or measured anchors
interpolated per angle, see ``case_ratios``) and sigma_i the white-noise sd; a grid over the
parameter box, then finer grids around the best point.

95 % intervals: bootstrap over seeds. Each replicate resamples, with replacement, the seeds of
every (design point, case) (spread by sqrt(n/(n-1)) about the point's mean, which the plain
bootstrap of n seeds shrinks; a point needs 2 seeds or more to contribute), refits every surrogate with the kernel found on the data (its
hyperparameters fixed), draws the experiment's value at each case from N(t_i, (r sigma_i)^2)
(one realisation per case, as above), and minimises again; the interval is the 2.5-97.5
percentile range of the replicates' optima. The same replicates give the bands of the
calibrated predictions (flux per case, Beverloo kd and slopes, empty times). Where the model
cannot reach the experiment (chi^2 per degree of freedom above 1), the draws of the experiment's
value are widened by the Birge ratio sqrt(chi^2 / dof): the misfit counts as unexplained error,
so a model that misses gets wider intervals, not confidently wrong ones.

Pure functions on arrays and data frames; ``run_calibration`` takes the runs table and explicit
output paths for the workflow's thin script (workflow/scripts/calibrate.py).
"""

from __future__ import annotations

import copy
import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .beverloo import fit_beverloo
from .reference import beverloo_reference, empty_time_reference, thesis_values

LEVEL = 0.95


# --- the experiment's side ----------------------------------------------------------------------

def experiment_areal_density() -> float:
    """g per cm^2 of particle cross-section in the experiment: its total mass over the summed
    disk areas of its particles (counts, diameters and number fractions from thesis-values)."""
    a = thesis_values()["apparatus"]
    mean_area = sum(f * np.pi * d ** 2 / 4 for f, d in zip(a["number_fractions"], a["diameters"]))
    return a["total_mass"] / (a["particles"] * mean_area / sum(a["number_fractions"]))


def experiment_flux(area_rate_m2_s):
    """A run's steady 2D volumetric rate (m^2/s) as the experiment's mass flux (g/s): the same
    cross-section rate of the experiment's disks. Independent of the model's shape and density,
    so spheres and disks compare alike."""
    return np.asarray(area_rate_m2_s, float) * 1e4 * experiment_areal_density()


def line_flux(kd_cm, slope, opening_cm):
    """Flux (g/s) on a Beverloo line flux^(2/3) = slope (D - kd), D in cm (0 below kd)."""
    return np.clip(slope * (np.asarray(opening_cm, float) - kd_cm), 0.0, None) ** 1.5


def experiment_targets(cases: pd.DataFrame) -> np.ndarray:
    """The experiment's flux (g/s) at each case (columns angle in degrees, opening in m) from its
    published Beverloo line; NaN at an angle the thesis gives no experimental slope for."""
    ref = beverloo_reference()["experiment"]
    slopes = {float(k): v for k, v in ref["slope_by_angle"].items()}
    return np.array([line_flux(ref["kd"], slopes[float(a)], 100 * d) if float(a) in slopes else np.nan
                     for a, d in zip(cases.angle, cases.opening)])


def total_mass_g() -> float:
    return float(thesis_values()["apparatus"]["total_mass"])


# --- the box correction: full-size flux over the small container's steady rate -----------------

def case_ratios(flux_ratio, cases: pd.DataFrame, field="calibration.flux_ratio") -> np.ndarray:
    """The box correction at each case (columns angle, opening): ``flux_ratio`` one number for
    every case, or measured anchors [{angle, opening, ratio}] (``box_flux_ratio``), linear in the
    opening between an angle's anchors and held at the nearest one beyond them. An angle with no
    anchor is an error: the correction differs between angles (docs/analyses.md#calibration)."""
    if not isinstance(flux_ratio, (list, tuple)):
        return np.full(len(cases), float(flux_ratio))
    by_angle = {}
    for a in flux_ratio:
        by_angle.setdefault(float(a["angle"]), []).append((float(a["opening"]), float(a["ratio"])))
    out = []
    for ang, d in zip(cases.angle.astype(float), cases.opening.astype(float)):
        if ang not in by_angle:
            raise ValueError(f"{field} has no anchor at angle {ang:g} (anchors at "
                             f"{', '.join(f'{x:g}' for x in sorted(by_angle))}): give one per angle of "
                             "the calibration's cases, or one number for all")
        xs, rs = zip(*sorted(by_angle[ang]))
        out.append(float(np.interp(d, xs, rs)))
    return np.array(out)


def reference_ratio(calib: dict):
    """The reference runs' box correction (the thesis' model): ``reference_flux_ratio``, or
    ``flux_ratio`` where that is one number for both; anchors measured with the calibrated model
    are not the thesis' model's, so with anchors it must be given."""
    if "reference_flux_ratio" in calib:
        return calib["reference_flux_ratio"]
    ratio = calib.get("flux_ratio", 1.0)
    if isinstance(ratio, (list, tuple)):
        raise ValueError("calibration.reference_flux_ratio is missing: calibration.flux_ratio gives "
                         "anchors measured with the calibrated model, and the reference runs "
                         "(calibration.reference: true, the thesis' model) need a box correction of "
                         "their own (a number or anchors)")
    return ratio


def box_flux_ratio(full, small) -> dict:
    """The box correction of one case from run datasets of the same model and case: the full-size
    runs' flux over the whole discharge (mean over their seeds) over the small container's steady
    rate (mean over its seeds), both without the stops at jams, with the ratio's standard error
    from the two seed scatters (NaN where a side has one seed); and ``ratio_with_jams``, the
    full-size flux with its stops, as the experiment's empty time counts them.

    The fit uses ``ratio``: how long a run stands jammed before a tap frees it is the release
    rule's (docs/model.md#jam-rules), not a property calibrated here, and one run's jam count scatters too much to
    anchor a correction on (docs/analyses.md#calibration)."""
    from .flux import steady_area_rate, whole_discharge_area_flux

    f = np.array([whole_discharge_area_flux(ds) for ds in full])
    fj = np.array([whole_discharge_area_flux(ds, jams=True) for ds in full])
    s = np.array([steady_area_rate(ds) for ds in small])
    if not (np.isfinite(f).all() and np.isfinite(s).all()) or not (f.size and s.size):
        raise ValueError("box_flux_ratio needs emptied full-size runs and small runs with a steady rate")

    def rel_se(x):
        return float(np.std(x, ddof=1) / np.sqrt(x.size) / np.mean(x)) if x.size > 1 else float("nan")

    ratio = float(f.mean() / s.mean())
    return dict(ratio=ratio, ratio_se=ratio * float(np.hypot(rel_se(f), rel_se(s))),
                ratio_with_jams=float(fj.mean() / s.mean()),
                full_flux_g_s=float(experiment_flux(f.mean())), small_flux_g_s=float(experiment_flux(s.mean())),
                full_runs=int(f.size), small_runs=int(s.size),
                full_jams=int(sum(int(ds.n_jams) for ds in full)))


# --- surrogates ---------------------------------------------------------------------------------

def _kernel(k):
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    return (ConstantKernel(1.0, (1e-2, 1e2)) * RBF(np.full(k, 0.5), (0.05, 20.0))
            + WhiteKernel(0.1, (1e-6, 2.0)))


@dataclass
class Surrogate:
    """The GP of one case on the unit cube of the parameters: its kernel (hyperparameters from
    scikit-learn's maximum-likelihood fit), the training points, its own y scaling, and the
    posterior solved once (Cholesky), so that predictions and bootstrap refits are plain numpy."""
    kernel: object
    x: np.ndarray
    y_mean: float
    y_std: float
    alpha: np.ndarray = field(repr=False)
    chol: np.ndarray = field(repr=False)
    y_scaled: np.ndarray = field(repr=False)

    @property
    def noise_level(self) -> float:
        return float(self.kernel.k2.noise_level)

    @property
    def noise_sd(self) -> float:
        """Seed-to-seed sd of one run (the WhiteKernel's level), in the data's units."""
        return float(np.sqrt(self.noise_level) * self.y_std)

    def predict(self, u, return_std=False):
        """Posterior mean (and the sd of that mean: the white term is the scatter of a run, not
        of the mean) at unit-cube points u."""
        u = np.atleast_2d(np.asarray(u, float))
        ks = self.kernel.k1(u, self.x)
        m = self.y_mean + self.y_std * (ks @ self.alpha)
        if not return_std:
            return m
        from scipy.linalg import solve_triangular

        v = solve_triangular(self.chol, ks.T, lower=True)
        var = np.clip(self.kernel.k1.diag(u) - np.sum(v ** 2, axis=0), 0.0, None)
        return m, self.y_std * np.sqrt(var)


def _posterior(kernel, x, y, y_mean, y_std) -> Surrogate:
    from scipy.linalg import cho_solve, cholesky

    k = kernel(x) + 1e-10 * np.eye(len(x))
    chol = cholesky(k, lower=True)
    ys = (y - y_mean) / y_std
    return Surrogate(kernel, x, y_mean, y_std, cho_solve((chol, True), ys), chol, ys)


def fit_surrogate(u, y, kernel=None, scale=None, random_state=0, restarts=1) -> Surrogate:
    """A GP of y over the unit-cube points u: the kernel's hyperparameters fitted by maximum
    likelihood (scikit-learn, from the default start and ``restarts`` random ones), or ``kernel`` (with its y ``scale``, (mean, sd))
    taken as it is, as the bootstrap refits do."""
    u, y = np.atleast_2d(np.asarray(u, float)), np.asarray(y, float)
    if kernel is not None:
        return _posterior(kernel, u, y, *scale)
    from sklearn.gaussian_process import GaussianProcessRegressor

    m, s = float(np.mean(y)), float(np.std(y))
    s = s if s > 0 else 1.0
    gp = GaussianProcessRegressor(_kernel(u.shape[1]), n_restarts_optimizer=restarts, normalize_y=False,
                                  random_state=random_state)
    gp.fit(u, (y - m) / s)
    return _posterior(gp.kernel_, u, y, m, s)


# --- the fit ------------------------------------------------------------------------------------

def _unit(x, bounds):
    lo, hi = np.asarray(bounds, float).T
    return (np.asarray(x, float) - lo) / (hi - lo)


def _from_unit(u, bounds):
    lo, hi = np.asarray(bounds, float).T
    return lo + np.asarray(u, float) * (hi - lo)


def _grid(k, n=None):
    """Candidate points on the unit cube: a regular grid (1 or 2 parameters) or a Sobol set."""
    if k == 1:
        return np.linspace(0, 1, n or 401)[:, None]
    if k == 2:
        g = np.linspace(0, 1, n or 41)
        return np.array(list(itertools.product(g, g)))
    from scipy.stats import qmc

    return qmc.Sobol(k, seed=0).random(2 ** 12)


def minimise(surrogates, targets, sigmas, ratio=1.0, grid=None, refine=3):
    """The unit-cube point minimising sum ((r_i m_i(u) - t_i) / sigma_i)^2 over the cases
    given (``ratio``: r_i, one number or one per surrogate), and that minimum: the best point of
    a grid over the box, then ``refine`` rounds of a finer grid (11 points a side) around the best
    point so far, within the box."""
    k = surrogates[0].x.shape[1]
    grid = _grid(k) if grid is None else grid
    t, s = np.asarray(targets, float), np.asarray(sigmas, float)
    ratios = np.broadcast_to(np.asarray(ratio, float), (len(surrogates),))

    def chi2(u):
        pred = np.stack([r * sg.predict(u) for r, sg in zip(ratios, surrogates)], axis=1)
        return np.sum(((pred - t) / s) ** 2, axis=1)

    values = chi2(grid)
    best = int(np.argmin(values))
    u, v = grid[best], float(values[best])
    step = 1.0 / (len(grid) - 1) if k == 1 else (1.0 / (round(len(grid) ** 0.5) - 1) if k == 2 else 0.1)
    for _ in range(refine):
        axes = [np.clip(np.linspace(x - step, x + step, 11), 0.0, 1.0) for x in u]
        local = np.array(list(itertools.product(*axes)))
        lv = chi2(local)
        j = int(np.argmin(lv))
        if lv[j] < v:
            u, v = local[j], float(lv[j])
        step /= 5.0
    return u, v


def _resample(y, rows, rng):
    """y with each design point's seeds drawn with replacement from its own, spread about the
    point's mean by sqrt(n / (n - 1)) so that a resample of n seeds has their variance (the plain
    bootstrap shrinks it by (n - 1) / n: half, for 2 seeds). A point of one seed is kept."""
    out = np.array(y, float)
    for r in rows:
        n = len(r)
        if n > 1:
            mean = y[r].mean()
            out[r] = mean + np.sqrt(n / (n - 1)) * (y[r[rng.integers(0, n, n)]] - mean)
    return out


@dataclass
class Calibration:
    """What a fit found: the estimate and 95 % interval of each parameter, the bootstrap
    replicates' optima (rows) and the prediction (flux, g/s, in the experiment's definition) at
    every case at the estimate and in each replicate."""
    names: list
    bounds: list
    estimate: dict
    interval: dict
    chi2: float
    cases: pd.DataFrame                 # angle, opening, role, target, sigma, fitted, prediction, lo, hi
    boot: np.ndarray                    # (replicates, parameters)
    boot_predictions: np.ndarray        # (replicates, cases)
    surrogates: list = field(repr=False, default_factory=list)
    ratio: np.ndarray | float = 1.0     # the box correction per case (or one for all)
    birge: float = 1.0                  # sqrt(chi2 / dof), at least 1: the scale of the target draws

    def predict(self, values) -> np.ndarray:
        """The experiment-definition flux at every case for parameter values {name: value}."""
        u = _unit([values[n] for n in self.names], self.bounds)[None, :]
        ratios = np.broadcast_to(np.asarray(self.ratio, float), (len(self.surrogates),))
        return np.array([r * float(sg.predict(u)[0]) for r, sg in zip(ratios, self.surrogates)])


def case_table(obs: pd.DataFrame) -> pd.DataFrame:
    """The distinct cases of the observations, in a fixed order, with the role column."""
    cols = ["angle", "opening"] + (["role"] if "role" in obs else [])
    cases = obs[cols].drop_duplicates(["angle", "opening"]).sort_values(["angle", "opening"])
    if "role" not in cases:
        cases["role"] = "fit"
    return cases.reset_index(drop=True)


def calibrate(obs: pd.DataFrame, names, bounds, targets=None, fit_angles=None, ratio=1.0,
              n_boot=200, rng=0, cases=None) -> Calibration:
    """Fit the parameters ``names`` (within ``bounds``, [(lo, hi)]) to the targets.

    ``obs``: one row per run with columns point, angle, opening, seed, flux (a run's steady flux
    in g/s) and one column per parameter (design runs only). ``targets``: the value to match at
    each case of ``case_table(obs)`` (default: the experiment's lines); a case is fitted when its
    role is 'fit', its target is finite and (if given) its angle is in ``fit_angles``; the others
    are predicted only. ``ratio``: the prediction compared with a target is r_i x flux, r_i from
    ``case_ratios`` (one number, or anchors per angle)."""
    rng = np.random.default_rng(rng)
    cases = case_table(obs) if cases is None else cases.reset_index(drop=True)
    t = experiment_targets(cases) if targets is None else np.asarray(targets, float)
    ratio = case_ratios(ratio, cases)
    fitted = (cases.role.to_numpy() == "fit") & np.isfinite(t)
    if fit_angles is not None:
        fitted &= np.isin(cases.angle.to_numpy(float), np.asarray(fit_angles, float))
    if not fitted.any():
        raise ValueError("no case to fit: none has a finite target among the fitted angles")
    groups = []
    for a, d in zip(cases.angle, cases.opening):
        g = obs[np.isclose(obs.angle, a) & np.isclose(obs.opening, d) & np.isfinite(obs.flux)]
        if len(g) < 3:
            raise ValueError(f"case angle={a:g} opening={d:g} has {len(g)} finite runs; a surrogate "
                             "needs at least 3")
        groups.append(g)
    surrogates = [fit_surrogate(_unit(g[names].to_numpy(float), bounds), g.flux.to_numpy(float))
                  for g in groups]
    # One run's scatter, pooled over the cases as a relative sd (each case's WhiteKernel alone
    # rests on a few replicates), times each case's mean flux.
    cv = float(np.sqrt(np.mean([(sg.noise_sd / sg.y_mean) ** 2 for sg in surrogates])))
    sig = np.array([r * cv * abs(sg.y_mean) for r, sg in zip(ratio, surrogates)])
    idx = np.flatnonzero(fitted)
    grid = _grid(len(names))
    u_hat, chi2 = minimise([surrogates[i] for i in idx], t[idx], sig[idx], ratio[idx], grid)
    pred = np.array([r * float(sg.predict(u_hat[None, :])[0]) for r, sg in zip(ratio, surrogates)])
    # Where the model cannot reach the experiment within the seed scatter (chi^2 per degree of
    # freedom above 1), the misfit is error the scatter does not explain: the experiment's value
    # is drawn with the scatter scaled by the Birge ratio sqrt(chi^2 / dof), never below 1.
    dof = max(1, idx.size - len(names))
    birge = max(1.0, float(np.sqrt(chi2 / dof)))

    boot, boot_pred = [], []
    # each case's rows by design point, to resample the seeds of every point
    blocks = [[np.flatnonzero(g.point.to_numpy() == p) for p in np.unique(g.point.to_numpy())] for g in groups]
    for _ in range(n_boot):
        refits = []
        for sg, rows in zip(surrogates, blocks):
            refits.append(fit_surrogate(sg.x, sg.y_mean + sg.y_std * _resample(sg.y_scaled, rows, rng),
                                        kernel=sg.kernel, scale=(sg.y_mean, sg.y_std)))
        tb = t[idx] + rng.normal(0.0, birge * sig[idx])
        ub, _ = minimise([refits[i] for i in idx], tb, sig[idx], ratio[idx], grid)
        boot.append(ub)
        boot_pred.append([r * float(sg.predict(ub[None, :])[0]) for r, sg in zip(ratio, refits)])
    boot = _from_unit(np.array(boot).reshape(-1, len(names)), bounds)
    boot_pred = np.array(boot_pred).reshape(-1, len(cases))
    est = dict(zip(names, _from_unit(u_hat, bounds).tolist()))
    q = [50 * (1 - LEVEL), 50 * (1 + LEVEL)]
    interval = {n: tuple(np.percentile(boot[:, j], q)) if n_boot else (np.nan, np.nan)
                for j, n in enumerate(names)}
    lo, hi = (np.percentile(boot_pred, q, axis=0) if n_boot else (np.full(len(cases), np.nan),) * 2)
    table = cases.copy()
    table["target"] = t
    table["flux_ratio"] = ratio
    table["sigma"] = sig
    table["fitted"] = fitted
    table["prediction"] = pred
    table["lo"], table["hi"] = lo, hi
    table["residual"] = t - pred
    table["z"] = (t - pred) / sig
    return Calibration(list(names), [tuple(b) for b in bounds], est, interval, chi2, table, boot,
                       boot_pred, surrogates, ratio, birge)


# --- what the calibration says about the experiment's numbers -----------------------------------

def beverloo_of(angles, openings_m, flux):
    """(kd cm, {angle: slope}) of a joint Beverloo fit to fluxes (g/s) at openings (m); None
    where it cannot be fitted."""
    try:
        f = fit_beverloo(angles, 100 * np.asarray(openings_m, float), flux)
    except (ValueError, np.linalg.LinAlgError):
        return None
    return f


def runs_beverloo(runs: pd.DataFrame, observable="empty_time") -> dict:
    """The joint Beverloo fit (one kd, a slope per angle) of run rows (``tables.run_row``: angle,
    opening, the ``observable``'s column), each run's flux taken as the experiment's mass flux,
    beside the experiment's lines: kd, slopes and their 95 % intervals, and per run its flux,
    the fit's line and the experiment's at its case. ValueError, naming what is missing,
    where the runs cannot determine the fit: a run without the observable (one that did not
    empty has no empty-time flux), fewer than two openings, or no more runs than parameters."""
    column = OBSERVABLES[observable]
    runs = runs.reset_index(drop=True)
    flux = experiment_flux(runs[column].to_numpy(float))
    bad = ~(np.isfinite(flux) & (flux > 0))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        why = ("has no steady rate" if observable == "steady_rate"
               else "did not empty, so it has no whole-discharge flux")
        raise ValueError(f"{runs.path[i] if 'path' in runs else f'run {i}'}: {why} "
                         f"(observable {observable}); leave it out or use another observable")
    openings = sorted(set(runs.opening.astype(float)))
    if len(openings) < 2:
        raise ValueError(f"every run has opening {openings[0]:g} m: a Beverloo line needs runs at two "
                         "openings or more")
    angles = sorted(set(runs.angle.astype(float)))
    if len(runs) <= 1 + len(angles):
        raise ValueError(f"{len(runs)} runs at {len(angles)} angle(s): one kd and a slope per angle "
                         f"need more than {1 + len(angles)} runs")
    fit = fit_beverloo(runs.angle, 100 * runs.opening.astype(float), flux)
    ref = beverloo_reference()["experiment"]
    exp_slopes = {float(k): float(v) for k, v in ref["slope_by_angle"].items()}
    points = pd.DataFrame({"angle": runs.angle.astype(float), "opening": runs.opening.astype(float),
                           "seed": runs.seed.astype(int), "flux": flux})
    points["fit"] = [line_flux(fit.kd, fit.slopes[a], 100 * d) for a, d in zip(points.angle, points.opening)]
    points["experiment"] = experiment_targets(points)
    return {"fit": fit, "experiment_kd": float(ref["kd"]),
            "experiment_slopes": {a: exp_slopes.get(a, np.nan) for a in angles}, "points": points}


def calibrated_numbers(cal: Calibration) -> pd.DataFrame:
    """The calibrated model's kd, slopes, empty times of the quoted cases and flux per case, each
    with its bootstrap 95 % interval (long format: quantity, angle, opening, value, lo, hi)."""
    c = cal.cases
    use = c.role.to_numpy() == "fit"
    rows = []

    def numbers(pred):
        out = {}
        f = beverloo_of(c.angle[use], c.opening[use], pred[use])
        if f is not None:
            out[("kd", np.nan, np.nan)] = f.kd
            for a, s in f.slopes.items():
                out[("slope", a, np.nan)] = s
        for q in empty_time_reference():
            hit = np.isclose(c.angle, q["angle_deg"]) & np.isclose(100 * c.opening, q["opening"])
            if hit.any():
                out[("empty_time", float(q["angle_deg"]), q["opening"] / 100)] = \
                    total_mass_g() / pred[np.flatnonzero(hit)[0]]
        for a, d, p in zip(c.angle, c.opening, pred):
            out[("flux", float(a), float(d))] = p
        return out

    best = numbers(c.prediction.to_numpy(float))
    reps = [numbers(p) for p in cal.boot_predictions]
    for key, v in best.items():
        vals = np.array([r.get(key, np.nan) for r in reps], float)
        vals = vals[np.isfinite(vals)]
        lo, hi = np.percentile(vals, [50 * (1 - LEVEL), 50 * (1 + LEVEL)]) if vals.size else (np.nan, np.nan)
        rows.append(dict(quantity=key[0], angle=key[1], opening=key[2], value=v, lo=lo, hi=hi))
    return pd.DataFrame(rows)


def observed_numbers(obs: pd.DataFrame, ratio=1.0, field="calibration.reference_flux_ratio") -> pd.DataFrame:
    """The same numbers from runs themselves (the reference runs: ours with the thesis' model):
    seed means of r x flux (r from ``case_ratios``) with t-intervals, their Beverloo fit with its
    95 % intervals."""
    from scipy import stats

    rows = []
    per = obs.groupby(["angle", "opening", "role"]).flux.agg(["mean", "std", "count"]).reset_index()
    box = case_ratios(ratio, per, field)
    per["mean"] *= box
    per["std"] *= box
    tq = stats.t.ppf(0.5 + LEVEL / 2, np.maximum(per["count"] - 1, 1))
    half = np.where(per["count"] > 1, tq * per["std"] / np.sqrt(per["count"]), np.nan)
    for r, h in zip(per.itertuples(), half):
        rows.append(dict(quantity="flux", angle=r.angle, opening=r.opening, value=r.mean, lo=r.mean - h,
                         hi=r.mean + h))
        for q in empty_time_reference():
            if np.isclose(r.angle, q["angle_deg"]) and np.isclose(100 * r.opening, q["opening"]):
                rows.append(dict(quantity="empty_time", angle=r.angle, opening=r.opening,
                                 value=total_mass_g() / r.mean, lo=total_mass_g() / (r.mean + h),
                                 hi=total_mass_g() / (r.mean - h) if r.mean > h else np.inf))
    fit = per[per.role == "fit"]
    f = beverloo_of(fit.angle, fit.opening, fit["mean"])
    if f is not None:
        rows.append(dict(quantity="kd", angle=np.nan, opening=np.nan, value=f.kd, lo=f.kd_ci[0], hi=f.kd_ci[1]))
        for a, s in f.slopes.items():
            rows.append(dict(quantity="slope", angle=a, opening=np.nan, value=s, lo=f.slopes_ci[a][0],
                             hi=f.slopes_ci[a][1]))
    return pd.DataFrame(rows)


def published_numbers(source, cases: pd.DataFrame) -> pd.DataFrame:
    """The experiment's ('experiment') or the thesis DEM's ('plastic', 'elastic') published kd,
    slopes, quoted empty times and the flux its line gives at each case (no intervals)."""
    ref = beverloo_reference()[source]
    slopes = {float(k): v for k, v in ref["slope_by_angle"].items()}
    rows = [dict(quantity="kd", angle=np.nan, opening=np.nan, value=ref["kd"])]
    rows += [dict(quantity="slope", angle=a, opening=np.nan, value=s) for a, s in slopes.items()]
    rows += [dict(quantity="empty_time", angle=float(q["angle_deg"]), opening=q["opening"] / 100,
                  value=q[source]) for q in empty_time_reference()]
    rows += [dict(quantity="flux", angle=float(a), opening=float(d),
                  value=float(line_flux(ref["kd"], slopes[float(a)], 100 * d)))
             for a, d in zip(cases.angle, cases.opening) if float(a) in slopes]
    df = pd.DataFrame(rows)
    df["lo"], df["hi"] = np.nan, np.nan
    return df


SOURCES = {"experiment": "experiment", "thesis": "thesis DEM (plastic)",
           "reference": "ours, thesis' model", "calibrated": "ours, calibrated",
           "holdout": "ours, calibrated on 15° only"}


def fidelity_table(cal: Calibration, reference_obs: pd.DataFrame | None = None,
                   holdout: Calibration | None = None, reference_ratio=1.0) -> pd.DataFrame:
    """Experiment, thesis DEM, ours with the thesis' model (reference runs, if any, scaled by
    their own box correction ``reference_ratio``) and ours calibrated (and the hold-out fit, if
    any), side by side: one row per source and number."""
    parts = [published_numbers("experiment", cal.cases).assign(source="experiment"),
             published_numbers("plastic", cal.cases).assign(source="thesis")]
    if reference_obs is not None and len(reference_obs):
        parts.append(observed_numbers(reference_obs, reference_ratio).assign(source="reference"))
    parts.append(calibrated_numbers(cal).assign(source="calibrated"))
    if holdout is not None:
        parts.append(calibrated_numbers(holdout).assign(source="holdout"))
    df = pd.concat(parts, ignore_index=True)
    return df[["source", "quantity", "angle", "opening", "value", "lo", "hi"]]


def parameter_table(fits: dict) -> pd.DataFrame:
    """One row per fit ('all', 'holdout') and parameter: estimate, 95 % interval, chi^2."""
    rows = []
    for name, cal in fits.items():
        for p in cal.names:
            lo, hi = cal.interval[p]
            rows.append(dict(fit=name, parameter=p, estimate=cal.estimate[p], lo=lo, hi=hi,
                             low_bound=dict(zip(cal.names, cal.bounds))[p][0],
                             high_bound=dict(zip(cal.names, cal.bounds))[p][1], chi2=cal.chi2,
                             fitted_cases=int(cal.cases.fitted.sum()),
                             dof=max(1, int(cal.cases.fitted.sum()) - len(cal.names)), birge=cal.birge,
                             bootstrap=len(cal.boot)))
    return pd.DataFrame(rows)


def point_table(fits: dict) -> pd.DataFrame:
    """Every case of every fit: target, prediction with its band, residual and z = residual / sigma."""
    return pd.concat([cal.cases.assign(fit=name) for name, cal in fits.items()], ignore_index=True)


# --- the inputs and the preset ------------------------------------------------------------------

# calibration.observable: what of a run is compared with the experiment's flux. The steady rate
# (20-80 % of the discharge, jam stops out) suits a small container; a full-size design compares
# what the experiment measured, the fill over the empty time, jam stops and all, or that time
# less the stops (flowing_time) where small openings jam: how long a jam stands before a tap
# frees it is the release rule's (docs/model.md#jam-rules), and at 2.9 cm it can be half the discharge.
OBSERVABLES = {"steady_rate": "steady_area_rate", "empty_time": "whole_area_rate",
               "flowing_time": "flowing_area_rate"}


def observations(runs: pd.DataFrame, listing: pd.DataFrame, observable="steady_rate") -> pd.DataFrame:
    """The runs table of the calibration's files joined with its listing (point, role, parameter
    values) on the scene hash; ``flux``: the ``observable`` (``OBSERVABLES``) as the experiment's
    mass flux (g/s). A run that did not empty has no empty-time flux (NaN: left out of its case)."""
    obs = listing.drop(columns=["angle", "opening", "seed", "model"], errors="ignore").merge(
        runs, on="scene_hash", how="left", validate="one_to_one")
    missing = obs.status.isna()
    if missing.any():
        raise ValueError(f"{int(missing.sum())} calibration runs are missing from the runs table, "
                         f"e.g. {obs.path[missing].iloc[0]}")
    column = OBSERVABLES[observable]
    if column not in obs:
        raise ValueError(f"calibration.observable = {observable!r} needs the runs table's {column} "
                         "column: remake the table (snakemake remakes it when its code changes)")
    obs["flux"] = experiment_flux(obs[column])
    return obs


def calibrated_preset(cfg: dict, cal: Calibration, digits=4) -> dict:
    """The preset ``cfg`` (its grid, studies and scenes) with the calibrated model: the
    calibration's ``model:`` keys and the estimates (``digits`` significant digits) in its
    ``scene:`` and its release study's scene, its grid, survival, snapshot and release-study model
    the calibrated one; without the ``calibration:`` key, under the name 'calibrated'."""
    from ..campaign import deep_merge, set_dotted

    calib = cfg["calibration"]
    over = deep_merge(calib.get("model"), {})
    values = {k: float(f"{v:.{digits}g}") for k, v in cal.estimate.items()}
    for k, v in values.items():
        set_dotted(over, k, v)
    out = copy.deepcopy({k: v for k, v in cfg.items() if k != "calibration"})
    model = over.get("material", {}).get("model")
    out["scene"] = deep_merge(out.get("scene"), over)
    if model is None:
        model = out["scene"].get("material", {}).get("model", "plastic")
    out["grid"]["models"] = [model]
    for st in out.get("survival", []):
        st["model"] = model
    out["snapshot"]["model"] = model
    if out.get("release_study"):
        out["release_study"]["scene"] = deep_merge(out["release_study"].get("scene"), over)
        out["release_study"]["model"] = model
    text = "; ".join(f"{k} = {values[k]:g} [{cal.interval[k][0]:.3g}, {cal.interval[k][1]:.3g}]"
                     for k in cal.names)
    name = cfg.get("preset", {}).get("name", "preset")
    model_keys = ", ".join(f"{k}: {v}" for k, v in _flat(calib.get("model") or {}).items()) or "the base model"
    out["preset"] = dict(out.get("preset", {}), name="calibrated", quick=False, description=(
        f"The '{name}' preset with the model calibrated to the experiment's Beverloo lines by "
        f"snakemake calibrate ({model_keys}; {text}, 95 % bootstrap intervals)."),
        leaves_out=(cfg.get("preset", {}).get("leaves_out", "") + " The grid runs the calibrated model "
                    "only.").strip())
    return {"preset": out.pop("preset"), **out}


def _flat(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def run_calibration(runs: pd.DataFrame, listing: pd.DataFrame, cfg: dict, parameters, points, fidelity,
                    preset) -> dict:
    """The calibrate rule's work: join the runs with the design, fit on every fitted case
    ('all') and on the hold-out angles alone ('holdout', when the design has both the fitted
    and the predicted angles), and write the parameter, point and fidelity tables and the
    calibrated preset to the paths given. Returns {fit name: Calibration}."""
    import yaml

    calib = cfg["calibration"]
    names = list(calib["parameters"])
    bounds = [tuple(map(float, calib["parameters"][k])) for k in names]
    ratio = calib.get("flux_ratio", 1.0)
    n_boot = int(calib.get("bootstrap", 200))
    obs = observations(runs, listing, calib.get("observable", "steady_rate"))
    design, ref = obs[obs.point >= 0], obs[obs.point < 0]
    ref_ratio = reference_ratio(calib) if len(ref) else 1.0
    fits = {"all": calibrate(design, names, bounds, ratio=ratio, n_boot=n_boot, rng=0)}
    hold = calib.get("holdout", {})
    fit_a, pred_a = hold.get("fit", [15]), hold.get("predict", [60])
    angles = set(design.angle.astype(float))
    if set(map(float, fit_a)) & angles and set(map(float, pred_a)) & angles:
        fits["holdout"] = calibrate(design, names, bounds, fit_angles=fit_a, ratio=ratio, n_boot=n_boot, rng=1)
    parameter_table(fits).to_csv(parameters, index=False)
    point_table(fits).to_csv(points, index=False)
    fidelity_table(fits["all"], ref, fits.get("holdout"), ref_ratio).to_csv(fidelity, index=False)
    cal_preset = calibrated_preset(cfg, fits["all"])
    Path(preset).write_text(
        "# Written by snakemake calibrate (hopper_sim.analysis.calibration.calibrated_preset):\n"
        f"# the '{cfg.get('preset', {}).get('name', 'preset')}' preset with the calibrated model.\n"
        "# snakemake -j2 --configfile THIS_FILE runs it.\n"
        + yaml.safe_dump(cal_preset, sort_keys=False, allow_unicode=True, width=100))
    return fits
