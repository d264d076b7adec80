"""The campaign's fits as tables: Beverloo per model beside the references, survival and tau,
and the maximum-likelihood laws of tau(D) and <s>(D) with their comparison."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .beverloo import fit_beverloo
from .flow_laws import compare, constant_mean, fit_exponential, fit_power, pool_cases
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
    row = dict(**key, jams=est.jams, flow_time=est.flow_time, intervals=len(iv), tau=est.tau,
               tau_lo=est.low, tau_hi=est.high)
    if "particles" in iv:  # <s>, the mean avalanche, geometric with a profile interval
        s, lo, hi = constant_mean(pool_cases(np.zeros(len(iv)), iv.particles, iv.observed.astype(bool),
                                             "count"))
        row.update(particles=int(iv.particles.sum()), s_mean=s, s_lo=lo, s_hi=hi)
    return row


def _kd(beverloo, model):
    """The Beverloo kd of a model's area-rate fit (0 where there is none), as the tau law uses."""
    fit = beverloo[(beverloo.source == "ours") & (beverloo.model == model) & (beverloo.quantity == "area_rate")]
    return float(fit.kd.dropna().iloc[0]) if fit.kd.notna().any() else 0.0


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
        kd = _kd(beverloo, m)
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


QUANTITIES = {"tau": ("duration", "time"), "s": ("particles", "count")}
LAW_PARAMS = ["A", "alpha", "mu0", "C", "k"]


def _law_fits(cases, kd, d):
    """Power law, exponential with k = 2 and with k free: (fits, notes of those that failed)."""
    fits, notes = [], {}
    for name, fit in (("power", lambda: fit_power(cases, kd, d)),
                      ("exponential k=2", lambda: fit_exponential(cases, d, 2.0)),
                      ("exponential k free", lambda: fit_exponential(cases, d, None))):
        try:
            fits.append(fit())
        except ValueError as exc:
            notes[name] = str(exc)
    return fits, notes


def flow_law_table(intervals: pd.DataFrame, runs: pd.DataFrame, beverloo: pd.DataFrame) -> pd.DataFrame:
    """Both laws of tau(D) (flow time) and <s>(D) (particles) between jams, per angle and model,
    by maximum likelihood on the pooled intervals (censored ones included), with profile 95 %
    intervals and the comparison (AIC, Akaike weights; likelihood ratio of k free against 2)."""
    rows = []
    d = float(runs.mean_diameter.mean()) if len(runs) else np.nan
    if len(intervals):
        for (a, m), g in intervals.groupby(["angle", "model"]):
            kd = _kd(beverloo, m)
            for quantity, (column, family) in QUANTITIES.items():
                if column not in g:
                    continue
                cases = pool_cases(g.opening, g[column], g.observed.astype(bool), family)
                fits, notes = _law_fits(cases, kd, d)
                table = compare(fits).set_index("law")
                for f in fits:
                    row = dict(quantity=quantity, angle=a, model=m, law=f.law, kd=kd, d=d,
                               openings=f.n_cases, jams=f.jams, note="")
                    for p in LAW_PARAMS:
                        lo, hi = f.intervals.get(p, (np.nan, np.nan))
                        row.update({p: f.values.get(p, np.nan), f"{p}_lo": lo, f"{p}_hi": hi})
                    row.update(table.loc[f.law, ["loglik", "n_params", "aic", "delta_aic", "weight",
                                                 "lr_statistic", "lr_p_value"]].to_dict())
                    rows.append(row)
                for law, note in notes.items():
                    rows.append(dict(quantity=quantity, angle=a, model=m, law=law, kd=kd, d=d,
                                     openings=len(cases.opening), jams=int(cases.jams.sum()), note=note))
    cols = (["quantity", "angle", "model", "law", "openings", "jams"]
            + [c for p in LAW_PARAMS for c in (p, f"{p}_lo", f"{p}_hi")]
            + ["loglik", "n_params", "aic", "delta_aic", "weight", "lr_statistic", "lr_p_value", "kd", "d",
               "note"])
    return pd.DataFrame(rows, columns=cols)
