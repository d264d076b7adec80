"""Which sub-model moves the angle dependence: the sub-model study (``model_study:``).

The experiment's Beverloo lines share one kd, so at an opening D its 60 deg flux is its 15 deg
flux times ((D - kd) s_60 / ((D - kd) s_15))^(3/2) = (s_60 / s_15)^(3/2). The study runs the same
cases and seeds with each variant of the model (a rolling spring, another restitution, a size
spread, more wall friction, ...; the first is the reference) and asks of each: the flux at each
angle, and the steep hopper's flux over the shallow one's beside the experiment's ratio. This
module turns the study's runs table into one row per variant and opening.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .calibration import OBSERVABLES, experiment_flux, experiment_targets


def _mean_sem(v):
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    if not v.size:
        return np.nan, np.nan, 0
    sem = float(np.std(v, ddof=1) / np.sqrt(v.size)) if v.size > 1 else np.nan
    return float(v.mean()), sem, int(v.size)


def model_study_table(runs: pd.DataFrame, listing: pd.DataFrame, observable="steady_rate") -> pd.DataFrame:
    """One row per (variant, opening), variants in their listed order: for the shallowest and
    the steepest angle of the study, the mean flux over the seeds (g/s, the experiment's
    definition: ``observable`` of ``calibration.OBSERVABLES``) with its standard error and the
    number of runs that gave one; their ratio (steep over shallow) with its standard error (first
    order: the two relative errors in quadrature); the experiment's ratio at that opening (NaN
    where it gives no line at an angle); and, against the reference (the first variant), each
    flux's relative change and the ratio's difference."""
    column = OBSERVABLES[observable]
    obs = listing.merge(runs.drop(columns=["angle", "opening", "seed"], errors="ignore"), on="scene_hash",
                        how="left", validate="one_to_one")
    missing = obs[column].isna() & obs.status.isna()
    if missing.any():
        raise ValueError(f"{int(missing.sum())} sub-model study runs are missing from its runs table, "
                         f"e.g. {obs.path[missing].iloc[0]}")
    obs["flux"] = experiment_flux(obs[column].to_numpy(float))
    lo_a, hi_a = float(obs.angle.min()), float(obs.angle.max())
    if lo_a == hi_a:
        raise ValueError(f"model_study.angles = [{lo_a:g}]: the ratio needs two angles")
    rows = []
    for (order, variant, d), g in obs.groupby(["order", "variant", "opening"], sort=True):
        lo = _mean_sem(g.flux[np.isclose(g.angle, lo_a)])
        hi = _mean_sem(g.flux[np.isclose(g.angle, hi_a)])
        ratio = hi[0] / lo[0] if lo[0] > 0 else np.nan
        rel = np.sqrt(np.nansum([(hi[1] / hi[0]) ** 2, (lo[1] / lo[0]) ** 2])) if np.isfinite(hi[1] + lo[1]) else np.nan
        exp = experiment_targets(pd.DataFrame(dict(angle=[lo_a, hi_a], opening=[d, d])))
        rows.append(dict(order=int(order), variant=variant, opening=float(d), angle_low=lo_a, angle_high=hi_a,
                         flux_low=lo[0], flux_low_sem=lo[1], runs_low=lo[2],
                         flux_high=hi[0], flux_high_sem=hi[1], runs_high=hi[2],
                         ratio=ratio, ratio_sem=ratio * rel, experiment_ratio=float(exp[1] / exp[0]),
                         experiment_flux_low=float(exp[0]), experiment_flux_high=float(exp[1])))
    out = pd.DataFrame(rows).sort_values(["opening", "order"]).reset_index(drop=True)
    ref = out[out.order == out.order.min()].set_index("opening")
    for col in ("flux_low", "flux_high"):
        out[f"{col}_change"] = out[col].to_numpy() / ref[col].reindex(out.opening).to_numpy() - 1
    out["ratio_change"] = out.ratio.to_numpy() - ref.ratio.reindex(out.opening).to_numpy()
    return out.drop(columns="order")
