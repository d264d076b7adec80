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

from ..config_tree import deep_merge, free_parameters, set_dotted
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


def _interval_and_cases(names, boot, boot_pred, cases, target, ratio, sigma, fitted, pred, z):
    """What every fit reports from its bootstrap replicates (rows of ``boot``: the parameters'
    optima, of ``boot_pred``: the cases' predictions): each parameter's ``LEVEL`` interval (NaN
    without replicates), and the cases' table with target, box correction, sigma, fitted,
    prediction and its band, residual and z."""
    q = [50 * (1 - LEVEL), 50 * (1 + LEVEL)]
    some = len(boot) > 0
    interval = {n: tuple(np.percentile(boot[:, j], q)) if some else (np.nan, np.nan) for j, n in enumerate(names)}
    lo, hi = np.percentile(boot_pred, q, axis=0) if some else (np.full(len(cases), np.nan),) * 2
    table = cases.copy()
    table["target"] = target
    table["flux_ratio"] = ratio
    table["sigma"] = sigma
    table["fitted"] = fitted
    table["prediction"] = pred
    table["lo"], table["hi"] = lo, hi
    table["residual"] = target - pred
    table["z"] = z
    return interval, table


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
    interval, table = _interval_and_cases(names, boot, boot_pred, cases, t, ratio, sig, fitted, pred,
                                          (t - pred) / sig)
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
                    preset, observations_out=None) -> dict:
    """The calibrate rule's work: join the runs with the design, fit on every fitted case
    ('all') and on the hold-out angles alone ('holdout', when the design has both the fitted
    and the predicted angles), and write the parameter, point and fidelity tables and the
    calibrated preset to the paths given. Returns {fit name: Calibration}."""
    import yaml

    calib = cfg["calibration"]
    params = free_parameters(calib)
    names = list(params)
    bounds = [tuple(map(float, params[k])) for k in names]
    ratio = calib.get("flux_ratio", 1.0)
    n_boot = int(calib.get("bootstrap", 200))
    obs = observations(runs, listing, calib.get("observable", "steady_rate"))
    if observations_out is not None:
        obs.to_csv(observations_out, index=False)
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


# --- the sequential calibration of one parameter on a log scale (issue 38) ----------------------
#
# What the experiment measured is fixed at its measured values (the disks' friction, elasticity,
# restitution: the calibration's ``model:``); what it did not measure, the plate coupling
# mu_p kappa, is fitted on a log scale in rounds of fit -> propose -> run (the workflow's
# checkpoint calibration_round; docs/calibration.md). Per case, log flux is a low-order polynomial
# of x = log10(parameter) fitted by maximum likelihood, each run weighted by its own scatter (the
# window's batch-means error, or the measured seed scatter where a run has no window), and a run
# that did not deliver its observable (it jammed for good, or reached max_time, before its window
# or its discharge was complete) entering as an upper bound on its flux (a Tobit term,
# log Phi((log u - m) / s)). The estimate minimises the residuals to the experiment's values in
# log flux, each weighted by sqrt(scatter^2 + discrepancy^2): the model-discrepancy term, a few
# per cent, states how far a model that is right in kind may miss the experiment; without it a
# scatter of 0.1-0.4 % (the full-size seeds) lets the weights, not the model, decide.

DISCREPANCY = 0.03   # relative; see docs/calibration.md
SEED_SCATTER = 0.004  # relative sd of one full-size run's whole-discharge flux between seeds (0.1-0.4 %)


def _merge(intervals):
    """Overlapping [a, b] intervals merged, sorted."""
    out = []
    for a, b in sorted((float(a), float(b)) for a, b in intervals if b > a):
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return out


def _clock(t, lost):
    """Flowing time at each t: t less the merged ``lost`` intervals before it."""
    t = np.asarray(t, float)
    out = t.copy()
    for a, b in lost:
        out -= np.clip(t - a, 0.0, b - a)
    return out


def lost_time(jam_time, restart_time, wake):
    """The time that is not flow: each stop from a jam to the release after which particles left
    again, and the ``wake`` s after each such release (the particles a release shakes loose are
    its doing); merged. A last jam that no release freed is not in it."""
    from .flux import downtime_intervals

    stops = downtime_intervals(jam_time, restart_time)
    wakes = [(r, r + wake) for r in np.asarray(restart_time, float)[1:]] if wake > 0 else []
    return _merge([*map(tuple, stops), *wakes])


def dispersion(clock, batch=None) -> float:
    """c^2 of a stretch of exits on the flowing clock (sorted times of successive exits): the
    relative variance of the time per exit, by batch means, times the batch size, so that the
    relative standard error of a mean flux over n exits is sqrt(c^2 / n); 1 for Poisson exits.
    NaN with fewer than 4 batches."""
    d = np.diff(np.asarray(clock, float))
    n = d.size
    b = int(batch or max(10, n // 50))
    k = n // b
    if k < 4:
        return float("nan")
    durations = d[: k * b].reshape(k, b).sum(axis=1)
    return float(b * np.var(durations, ddof=1) / np.mean(durations) ** 2)


def window_length(c2, rel_error, fill, start=0.05, longest=0.6, step=0.05) -> float:
    """The window (fraction of the fill's particles) whose flux has relative standard error
    ``rel_error`` for exits of dispersion ``c2``: n = c2 / rel_error^2 exits, rounded up to a
    multiple of ``step``, at most ``longest`` (and ending before the fill is out)."""
    if not (rel_error > 0 and np.isfinite(c2) and c2 > 0):
        raise ValueError(f"window_length needs rel_error > 0 and a finite c2 > 0 (got {rel_error}, {c2})")
    w = float(np.ceil(c2 / rel_error ** 2 / fill / step - 1e-9) * step)
    return float(min(max(w, step), longest, 1.0 - start))


def window_flux(exit_time, exit_area, fill, start, end, jam_time=(), restart_time=(0.0,), wake=0.5,
                end_time=None) -> dict:
    """The flux (amount per flowing second) over the exits from the one that completes ``start``
    of the fill's ``fill`` particles to the one that completes ``end``: stops and release wakes
    (``lost_time``) off the clock, exits inside a wake not counted. ``complete``: the run got that
    far. Otherwise ``bound``: what left in the window (from the start, where the window had not
    begun) over the flowing time to ``end_time`` counting the last, unfreed stop as time, an
    upper bound on the window's flux for a run that jammed for good (the window would never
    complete). ``c2``: the window's dispersion (``dispersion``), ``rel_se`` = sqrt(c2 / exits)
    (c2 = 1, Poisson, where the window has too few exits for batch means)."""
    t = np.sort(np.asarray(exit_time, float))
    area = np.asarray(exit_area, float)[np.argsort(np.asarray(exit_time, float), kind="stable")]
    lost = lost_time(jam_time, restart_time, wake)
    in_wake = np.zeros(t.size, bool)
    for a, b in lost:
        in_wake |= (t > a) & (t <= b)
    clock = _clock(t, lost)
    i0, i1 = int(np.ceil(start * fill)), int(np.ceil(end * fill))
    out = dict(complete=t.size >= i1 > i0, flux=np.nan, bound=np.nan, c2=np.nan, rel_se=np.nan, exits=0)
    if out["complete"]:
        sel = np.arange(i0, i1)  # exits i0 + 1 .. i1 (0-based i0 .. i1 - 1), after the start's exit
        keep = sel[~in_wake[sel]]
        tau = clock[i1 - 1] - clock[max(i0 - 1, 0)]
        out.update(flux=float(area[keep].sum() / tau) if tau > 0 else np.nan, exits=int(keep.size))
        out["c2"] = dispersion(clock[sel][~in_wake[sel]])
        # too few exits for batch means: the Poisson value, c^2 = 1
        out["rel_se"] = float(np.sqrt((out["c2"] if np.isfinite(out["c2"]) else 1.0) / max(keep.size, 1)))
        return out
    end_t = float(end_time if end_time is not None else (t[-1] if t.size else 0.0))
    begun = t.size > i0 and i0 > 0
    first = i0 if begun else 0
    t0 = clock[i0 - 1] if begun else 0.0
    sel = np.arange(first, t.size)
    keep = sel[~in_wake[sel]]
    tau = float(_clock([end_t], lost)[0] - t0)
    out["bound"] = float(area[keep].sum() / tau) if tau > 0 else np.nan
    out["exits"] = int(keep.size)
    return out


def run_observation(ds, observable="flowing_time") -> dict:
    """One whole-discharge run's observation for the sequential fit, as the experiment's mass
    flux (g/s): its fill over its empty time (``observable`` empty_time) or over that time less
    the stops that a release ended (flowing_time). A run that did not empty is censored: what
    left over the time it ran (the same stops off the clock; a last, unfreed stop counts as
    time) is an upper bound on the flux it would have had."""
    from .flux import downtime_intervals, whole_discharge_area_flux

    status = ds.attrs["status"]
    if bool(ds.emptied):
        f = whole_discharge_area_flux(ds, jams=observable == "empty_time")
        return dict(flux=float(experiment_flux(f)), censored=False, bound=np.nan, rel_se=np.nan, c2=np.nan,
                    status=status)
    duration = float(ds.end_time)
    if observable != "empty_time":
        stops = downtime_intervals(ds.jam_time.values, ds.restart_time.values)
        duration -= float(np.sum(stops[:, 1] - stops[:, 0])) if len(stops) else 0.0
    area = float(np.sum(np.pi * ds.exit_radius.values ** 2))
    bound = float(experiment_flux(area / duration)) if duration > 0 and area > 0 else np.nan
    return dict(flux=np.nan, censored=True, bound=bound, rel_se=np.nan, c2=np.nan, status=status)


def window_observation(ds, start, wake=0.5) -> dict:
    """``window_flux`` of a run stopped after part of its fill (the window ends where its scene's
    ``time.stop_after_fraction`` stopped it), as the experiment's mass flux (g/s): an observation
    where the window is complete, an upper bound (censored) where the run ended before."""
    from ..io.netcdf import scene_of

    end = float(scene_of(ds)["time"]["stop_after_fraction"])
    w = window_flux(ds.exit_time.values, np.pi * ds.exit_radius.values ** 2, ds.sizes["atom"], start, end,
                    ds.jam_time.values, ds.restart_time.values, wake, float(ds.end_time))
    return dict(flux=float(experiment_flux(w["flux"])) if w["complete"] else np.nan,
                censored=not w["complete"], bound=float(experiment_flux(w["bound"])),
                rel_se=w["rel_se"], c2=w["c2"], status=ds.attrs["status"])


def sequential_targets(cases: pd.DataFrame) -> np.ndarray:
    """The experiment's flux (g/s) at each case: its fill over its quoted empty time where the
    thesis quotes one (60 deg / 4.5 cm: 15.87 s, 0 deg / 2.9 cm: 53 s), its Beverloo line
    elsewhere; NaN where it gives neither."""
    t = experiment_targets(cases)
    for q in empty_time_reference():
        hit = np.isclose(cases.angle.astype(float), q["angle_deg"]) & np.isclose(100 * cases.opening.astype(float),
                                                                                 q["opening"])
        t[np.asarray(hit)] = total_mass_g() / float(q["experiment"])
    return t


@dataclass
class Response:
    """One case's log flux against x = log10(parameter): a polynomial (coefficients, lowest
    first) fitted by maximum likelihood with censored runs, its covariance, and the case's
    scatter of one run (relative). ``predict(u)`` on the unit interval of x over the bounds,
    as ``Calibration.predict`` asks of a surrogate; ``flux(x)`` in g/s."""
    coef: np.ndarray
    cov: np.ndarray
    scatter: float
    x_bounds: tuple
    runs: int
    censored: int

    def log_flux(self, x, return_sd=False):
        x = np.asarray(x, float)
        basis = np.stack([x ** k for k in range(len(self.coef))], axis=-1)
        m = basis @ self.coef
        if not return_sd:
            return m
        return m, np.sqrt(np.clip(np.einsum("...i,ij,...j->...", basis, self.cov, basis), 0.0, None))

    def flux(self, x):
        return np.exp(self.log_flux(x))

    def predict(self, u):
        u = np.asarray(u, float).reshape(-1)
        lo, hi = self.x_bounds
        return self.flux(lo + u * (hi - lo))


def fit_response(x, log_y, sd, censored, degree=1) -> tuple:
    """(coefficients, covariance) of log y = sum_k c_k x^k by maximum likelihood: a normal term
    per observed run (sd its scatter in log y), log Phi((log u - m) / sd) per censored one (its
    log y the log of its bound u). Starts from weighted least squares on the observed runs."""
    from scipy import optimize, stats

    x, log_y, sd = (np.asarray(v, float) for v in (x, log_y, sd))
    cens = np.asarray(censored, bool)
    basis = np.stack([x ** k for k in range(degree + 1)], axis=1)
    w = 1.0 / sd ** 2
    obs = ~cens
    a = basis[obs] * np.sqrt(w[obs])[:, None]
    c0 = np.linalg.lstsq(a, log_y[obs] * np.sqrt(w[obs]), rcond=None)[0]

    def nll(c):
        m = basis @ c
        z = (log_y - m) / sd
        return 0.5 * np.sum(z[obs] ** 2) - np.sum(stats.norm.logcdf(z[cens]))

    c = optimize.minimize(nll, c0, method="BFGS").x if cens.any() else c0
    # Fisher information: w for an observed run, lambda (z + lambda) / sd^2 for a censored one
    z = (log_y - basis @ c) / sd
    lam = np.exp(stats.norm.logpdf(z) - stats.norm.logcdf(z))
    info_w = np.where(obs, w, lam * (z + lam) / sd ** 2)
    info = basis.T @ (basis * info_w[:, None])
    cov = np.linalg.pinv(info)
    return c, cov


@dataclass
class SequentialCalibration(Calibration):
    """A ``Calibration`` of one parameter on a log scale: ``surrogates`` are the cases'
    ``Response``s; also the discrepancy used, the runs' table with their observations, and chi^2
    per degree of freedom with the discrepancy and without it (the seed scatter alone)."""
    discrepancy: float = DISCREPANCY
    chi2_scatter_only: float = np.nan
    dof: int = 1
    observations: pd.DataFrame | None = None

    def predict(self, values) -> np.ndarray:
        x = np.log10(values[self.names[0]])
        return np.array([float(r.flux(x)) for r in self.surrogates])


def _degree(xs):
    """Linear in log10 of the parameter up to 3 distinct points, quadratic from 4."""
    return 1 if len(set(np.round(xs, 6))) < 4 else 2


def fit_sequential(obs: pd.DataFrame, name, bounds, cases=None, discrepancy=DISCREPANCY,
                   seed_scatter=SEED_SCATTER, n_draws=400, rng=0) -> SequentialCalibration:
    """Fit one parameter ``name`` (log scale, ``bounds`` = (lo, hi), lo > 0) to the experiment's
    values (``sequential_targets``) at the fitted cases of ``cases`` (angle, opening, role).

    ``obs``: one row per run: angle, opening, point, seed, ``name``, flux (g/s, NaN if
    censored), censored (bool), bound (g/s: the upper bound of a censored run), rel_se (the
    run's own relative error, NaN where it has none: then ``seed_scatter``). A case's scatter
    of one run is the rms of its runs' errors (at least ``seed_scatter``), or the sd of its
    replicate seeds where that is larger. A case with observations at fewer than 2 points (its
    runs censored) has no response: it is left out of the fit and its ``note`` says why.
    Estimate: the x = log10(value) on a fine grid over the
    bounds minimising chi^2 = sum_c (m_c(x) - log t_c)^2 / (s_c^2 + discrepancy^2). Interval:
    the 2.5-97.5 % range of the minimisers of ``n_draws`` draws, each drawing every response's
    coefficients from their likelihood's normal approximation and each target from
    N(log t_c, s_c^2 + discrepancy^2) widened by the Birge ratio where chi^2 / dof > 1."""
    lo, hi = map(float, bounds)
    if not 0 < lo < hi:
        raise ValueError(f"calibration.parameters.{name} = [{lo:g}, {hi:g}]: on a log scale allowed only "
                         "0 < low < high")
    rng = np.random.default_rng(rng)
    cases = (case_table(obs) if cases is None else cases).reset_index(drop=True)
    t = sequential_targets(cases)
    fitted = (cases.role.to_numpy() == "fit") & np.isfinite(t)
    if not fitted.any():
        raise ValueError("no case to fit: none of the fitted cases has an experimental value")
    xb = (np.log10(lo), np.log10(hi))
    responses, notes = [], []
    for a, d, role in zip(cases.angle, cases.opening, cases.role):
        g = obs[np.isclose(obs.angle, a) & np.isclose(obs.opening, d)]
        cens = g.censored.to_numpy(bool)
        points = len(set(np.round(g[name][~cens].astype(float), 12)))
        # a check is run once, at the estimate: its response is the constant it measured there
        measured_once = role == "check" and points == 1 and len(set(np.round(g[name].astype(float), 12))) == 1
        if points < 2 and not measured_once:
            # not dropped silently: the case is left out of this fit, and its note says why
            responses.append(None)
            notes.append(f"{int((~cens).sum())} observed, {int(cens.sum())} censored run(s): a response needs "
                         "observations at 2 points; not fitted" if role == "fit" else
                         f"{int((~cens).sum())} observed, {int(cens.sum())} censored run(s) at the estimate: "
                         "no measured value")
            continue
        notes.append(f"run at {name} = {float(g[name].iloc[0]):.4g} (the estimate), not fitted"
                     if measured_once else "")
        rel = np.where(np.isfinite(g.rel_se.to_numpy(float)), g.rel_se.to_numpy(float), seed_scatter)
        rel = np.maximum(rel, 1e-4)
        scatter = float(max(np.sqrt(np.mean(rel[~cens] ** 2)), seed_scatter))
        reps = g[~cens].groupby("point").flux.apply(lambda v: np.std(np.log(v), ddof=1) if len(v) > 1 else np.nan)
        if reps.notna().any():
            scatter = max(scatter, float(np.sqrt(np.nanmean(reps ** 2))))
        x = np.log10(g[name].to_numpy(float))
        log_y = np.log(np.where(cens, g.bound.to_numpy(float), g.flux.to_numpy(float)))
        sd = np.maximum(rel, scatter)
        coef, cov = fit_response(x, log_y, sd, cens, 0 if measured_once else _degree(x[~cens]))
        responses.append(Response(coef, cov, scatter, xb, len(g), int(cens.sum())))
    fitted &= np.array([r is not None for r in responses])
    if not fitted.any():
        raise ValueError("no case to fit: " + "; ".join(f"angle={a:g} opening={d:g}: {n}" for a, d, n in
                                                          zip(cases.angle, cases.opening, notes) if n))
    idx = np.flatnonzero(fitted)
    scat = np.array([r.scatter if r is not None else np.nan for r in responses])
    grid = np.linspace(*xb, 2001)
    logt = np.log(np.where(np.isfinite(t), t, 1.0))
    pred_grid = np.stack([r.log_flux(grid) if r is not None else np.full(grid.size, np.nan) for r in responses],
                         axis=1)  # (grid, cases)

    def chi2_of(pred, target, var):
        return np.sum((pred[:, idx] - target[idx]) ** 2 / var[idx], axis=1)

    var = scat ** 2 + discrepancy ** 2
    values = chi2_of(pred_grid, logt, var)
    best = int(np.argmin(values))
    x_hat, chi2 = float(grid[best]), float(values[best])
    dof = max(1, idx.size - 1)
    chi2_scatter = float(np.sum((pred_grid[best, idx] - logt[idx]) ** 2 / scat[idx] ** 2))
    birge = max(1.0, float(np.sqrt(chi2 / dof)))
    boot, boot_pred = [], []
    for _ in range(n_draws):
        coefs = [rng.multivariate_normal(r.coef, r.cov) if r is not None else None for r in responses]
        pg = np.stack([np.stack([grid ** k for k in range(len(c))], 1) @ c if c is not None
                       else np.full(grid.size, np.nan) for c in coefs], axis=1)
        tb = logt + rng.normal(0.0, birge * np.sqrt(var))
        j = int(np.argmin(chi2_of(pg, tb, var)))
        boot.append(grid[j])
        boot_pred.append(np.exp(pg[j]))
    boot = 10 ** np.array(boot).reshape(-1, 1)
    boot_pred = np.array(boot_pred).reshape(-1, len(cases))
    pred = np.exp(pred_grid[best])
    # sigma in g/s: the weight of each residual
    interval, table = _interval_and_cases([name], boot, boot_pred, cases, t, 1.0, np.sqrt(var) * pred, fitted,
                                          pred, (logt - np.log(pred)) / np.sqrt(var))
    table.insert(table.columns.get_loc("fitted"), "scatter", scat)
    table.insert(table.columns.get_loc("fitted"), "discrepancy", discrepancy)
    table["runs"] = [int((np.isclose(obs.angle, a) & np.isclose(obs.opening, d)).sum())
                     for a, d in zip(cases.angle, cases.opening)]
    table["censored_runs"] = [int((np.isclose(obs.angle, a) & np.isclose(obs.opening, d) & obs.censored).sum())
                              for a, d in zip(cases.angle, cases.opening)]
    table["note"] = notes
    return SequentialCalibration([name], [(lo, hi)], {name: float(10 ** x_hat)}, interval, chi2, table, boot,
                                 boot_pred, responses, 1.0, birge, discrepancy=discrepancy,
                                 chi2_scatter_only=chi2_scatter, dof=dof, observations=obs)


def propose(cal: SequentialCalibration, done_values, per_round=2, tolerance=0.2, min_spacing=0.05) -> dict:
    """The next round of a sequential design: {'done': bool, 'reason': str, 'points': [values]}.
    Done when the 95 % interval's width in log10 of the parameter is at most ``tolerance``.
    Otherwise ``per_round`` points: the estimate (one point), or the ends of its interval
    (two; more: spread evenly between them), each within the bounds, none within
    ``min_spacing`` (log10) of a point already run or proposed: the responses are then fitted
    where the estimate can lie."""
    name = cal.names[0]
    lo, hi = cal.bounds[0]
    x_hat = np.log10(cal.estimate[name])
    ilo, ihi = np.log10(cal.interval[name])
    width = float(ihi - ilo)
    if width <= tolerance:
        return dict(done=True, reason=f"the 95 % interval spans {width:.3f} in log10 {name}, within the "
                                      f"tolerance {tolerance:g}", points=[], width=width)
    cands = [x_hat] if per_round == 1 else list(np.linspace(ilo, ihi, per_round))
    # as the interval shrinks the candidates close in on the estimate; never outside the bounds
    seen = list(np.log10(np.asarray(done_values, float)))
    out = []
    for x in cands:
        x = float(np.clip(x, np.log10(lo), np.log10(hi)))
        if all(abs(x - s) >= min_spacing for s in seen):
            out.append(float(f"{10 ** x:.4g}"))
            seen.append(x)
    if not out:  # every candidate has been run: run the estimate itself, if that is new
        x = float(np.clip(x_hat, np.log10(lo), np.log10(hi)))
        if all(abs(x - s) >= min_spacing / 5 for s in seen):
            out = [float(f"{10 ** x:.4g}")]
    if not out:
        return dict(done=True, reason="every proposed point has been run already", points=[], width=width)
    return dict(done=False, reason=f"the 95 % interval spans {width:.3f} in log10 {name} (tolerance "
                                   f"{tolerance:g})", points=out, width=width)


# --- the sequential design's workflow steps (workflow/scripts/calibrate_round.py, calibrate.py) --

def sequential_observations(listing: pd.DataFrame, name, observable="flowing_time", wake=0.5,
                            scenes=None) -> pd.DataFrame:
    """The listing (``campaign.sequential_listing``) with each run's observation: a windowed
    run's ``window_observation``, another's ``run_observation``. Each file is opened and checked
    (``io.run_checks``), and, given ``scenes`` {path: scene}, compared with its scene."""
    from ..io.run_checks import check_run, check_scene_matches, open_run

    rows = []
    for r in listing.to_dict("records"):
        ds = open_run(r["path"])
        check_run(ds, r["path"])
        if scenes is not None:
            check_scene_matches(ds, scenes[r["path"]], r["path"])
        o = (window_observation(ds, r["window_start"], wake) if np.isfinite(r["window_start"])
             else run_observation(ds, observable))
        rows.append({**r, **o})
    return pd.DataFrame(rows)
