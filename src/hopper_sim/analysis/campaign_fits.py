"""The campaign's fits as tables: Beverloo per model beside the references, survival and tau."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .beverloo import fit_beverloo
from .reference import beverloo_reference
from .survival import exponential_tau, fit_tau_law, kaplan_meier


def _fit_rows(source, model, quantity, units, angle, opening, rate):
    try:
        fit = fit_beverloo(angle, opening, rate)
    except ValueError as exc:
        return [dict(source=source, model=model, quantity=quantity, units=units, note=str(exc))]
    rows = []
    for a, s in fit.slopes.items():
        c = fit.coefficient(a) if quantity == "area_rate" else np.nan
        c_ci = fit.coefficient_ci(a) if quantity == "area_rate" else (np.nan, np.nan)
        rows.append(dict(source=source, model=model, quantity=quantity, units=units, angle=a,
                         kd=fit.kd, kd_lo=fit.kd_ci[0], kd_hi=fit.kd_ci[1], slope=s,
                         slope_lo=fit.slopes_ci[a][0], slope_hi=fit.slopes_ci[a][1],
                         C=c, C_lo=c_ci[0], C_hi=c_ci[1], n=fit.n, rmse=fit.rmse, note=""))
    return rows


def beverloo_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Our joint fits (area rate in SI; the thesis' flux in g/s against D in cm) per model, and
    the experiment's and the thesis' published lines."""
    rows = []
    for model, g in runs.groupby("model"):
        rows += _fit_rows("ours", model, "area_rate", "V: m2 s-1, D and kd: m", g.angle, g.opening,
                          g.steady_area_rate)
        rows += _fit_rows("ours", model, "thesis_flux", "flux: g s-1, D and kd: cm", g.angle,
                          g.opening * 100, g.thesis_flux)
    for source, ref in beverloo_reference().items():
        for a, s in ref["slope_by_angle"].items():
            rows.append(dict(source="experiment" if source == "experiment" else "thesis",
                             model="" if source == "experiment" else source, quantity="thesis_flux",
                             units="flux: g s-1, D and kd: cm", angle=float(a), kd=ref["kd"], slope=s,
                             note="published"))
    return pd.DataFrame(rows)


def _tau_row(iv, **key):
    est = exponential_tau(iv.duration, iv.observed.astype(bool))
    return dict(**key, jams=est.jams, flow_time=est.flow_time, intervals=len(iv), tau=est.tau,
                tau_lo=est.low, tau_hi=est.high)


def survival_tables(intervals: pd.DataFrame, runs: pd.DataFrame, beverloo: pd.DataFrame, studies):
    """(Kaplan-Meier curves of the survival studies, tau per case, tau-law fits per angle/model)."""
    curves, taus, laws = [], [], []
    for st in studies:
        sel = intervals[np.isclose(intervals.angle, st["angle"]) & np.isclose(intervals.opening, st["opening"])
                        & (intervals.model == st["model"]) & intervals.seed.isin(st["seeds"])]
        label = f"{st['model']} {st['angle']:g} deg, D = {100 * st['opening']:g} cm"
        if len(sel):
            km = kaplan_meier(sel.duration, sel.observed.astype(bool))
            curves.append(pd.DataFrame(dict(study=label, time=km.time, survival=km.survival,
                                            low=km.low, high=km.high)))
            taus.append(_tau_row(sel, study=label, angle=float(st["angle"]), opening=float(st["opening"]),
                                 model=st["model"], runs=len(st["seeds"])))
    for (a, d, m), iv in intervals.groupby(["angle", "opening", "model"]):
        taus.append(_tau_row(iv, study="", angle=a, opening=d, model=m, runs=iv.seed.nunique()))
    tau = pd.DataFrame(taus)
    grid = tau[tau.study == ""]
    d_mean = float(runs.mean_diameter.mean()) if len(runs) else np.nan
    for (a, m), g in grid.groupby(["angle", "model"]):
        fit = beverloo[(beverloo.source == "ours") & (beverloo.model == m) & (beverloo.quantity == "area_rate")]
        kd = float(fit.kd.dropna().iloc[0]) if fit.kd.notna().any() else 0.0
        try:
            law = fit_tau_law(g.opening, g.tau, kd, d_mean)
            laws.append(dict(angle=a, model=m, alpha=law.alpha, alpha_lo=law.alpha_ci[0],
                             alpha_hi=law.alpha_ci[1], prefactor=law.prefactor, kd=kd, d=d_mean,
                             n=law.n, note=""))
        except ValueError as exc:
            laws.append(dict(angle=a, model=m, kd=kd, d=d_mean, note=str(exc)))
    curve = pd.concat(curves, ignore_index=True) if curves else pd.DataFrame(
        columns=["study", "time", "survival", "low", "high"])
    law_df = pd.DataFrame(laws, columns=["angle", "model", "alpha", "alpha_lo", "alpha_hi", "prefactor",
                                         "kd", "d", "n", "note"])
    return curve, tau, law_df
