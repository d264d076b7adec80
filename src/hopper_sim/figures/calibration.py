"""The calibration figure: flux^(2/3) against D per angle, the experiment's and the thesis' lines
beside our thesis-model runs and the calibrated surrogate's prediction with its 95 % band."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..analysis.reference import beverloo_reference  # noqa: E402
from .output import save  # noqa: E402

COLOURS = {"experiment": "black", "thesis": "tab:grey", "reference": "tab:blue", "calibrated": "tab:red",
           "holdout": "tab:orange"}


def _line(ax, kd, slope, d, **kw):
    ax.plot(d, np.clip(slope * (d - kd), 0, None), **kw)


def calibration(outputs, points, fidelity):
    """One panel per angle of the calibration's cases (fitted ones and checks)."""
    points, fid = pd.read_csv(points), pd.read_csv(fidelity)
    angles = sorted(points.angle.unique())
    fig, axes = plt.subplots(1, len(angles), figsize=(4.0 * len(angles), 3.6), squeeze=False)
    d = np.linspace(0.5, 4.8, 60)
    refs = beverloo_reference()
    for ax, a in zip(axes[0], angles):
        for src, key, style in (("experiment", "experiment", ":"), ("thesis", "plastic", "--")):
            slopes = {float(k): v for k, v in refs[key]["slope_by_angle"].items()}
            if a in slopes:
                _line(ax, refs[key]["kd"], slopes[a], d, color=COLOURS[src], ls=style, lw=1,
                      label=f"{'experiment' if src == 'experiment' else 'thesis DEM'} line")
        ours = fid[(fid.source == "reference") & (fid.quantity == "flux") & np.isclose(fid.angle, a)]
        if len(ours):
            y = ours.value ** (2 / 3)
            err = [y - np.clip(ours.lo, 0, None).fillna(ours.value) ** (2 / 3),
                   ours.hi.fillna(ours.value) ** (2 / 3) - y]
            ax.errorbar(100 * ours.opening, y, yerr=err, fmt="o", ms=4, color=COLOURS["reference"],
                        label="ours, thesis' model")
        for fit, marker in (("all", "s"), ("holdout", "^")):
            p = points[(points.fit == fit) & np.isclose(points.angle, a)].sort_values("opening")
            if not len(p):
                continue
            colour = COLOURS["calibrated" if fit == "all" else "holdout"]
            label = "calibrated (surrogate)" if fit == "all" else "calibrated on 15° only"
            ax.fill_between(100 * p.opening, np.clip(p.lo, 0, None) ** (2 / 3), np.clip(p.hi, 0, None) ** (2 / 3),
                            color=colour, alpha=0.2, lw=0)
            ax.plot(100 * p.opening, p.prediction ** (2 / 3), marker=marker, ms=4, color=colour, lw=1,
                    mfc=colour if fit == "all" else "none", label=label)
        ax.set_title(f"θ = {a:g}°")
        ax.set_xlabel("D (cm)")
        if ax is axes[0][0]:
            ax.set_ylabel("flux$^{2/3}$ ((g/s)$^{2/3}$)")
        ax.set_xlim(0, 4.8)
        ax.set_ylim(0, None)
        ax.legend(fontsize=6)
    fig.tight_layout()
    save(fig, outputs)


def calibration_rounds(outputs, observations, parameters, points):
    """One panel per case of the calibration: every run's flux (g/s, the experiment's
    definition) against the first free parameter (log scale where the design is sequential),
    runs that did not deliver their observable drawn at their upper bound (down triangles), the
    experiment's value with the weight of its residual (line and band), the estimate with its
    95 % interval (vertical line and band) and the fit's prediction there."""
    obs, par, pts = pd.read_csv(observations), pd.read_csv(parameters), pd.read_csv(points)
    par = par[par.fit == "all"].iloc[0] if "fit" in par else par.iloc[0]
    name = par.parameter
    pts = pts[pts.fit == "all"] if "fit" in pts else pts
    if "point" in obs:
        obs = obs[obs.point >= 0]  # the reference runs (the thesis' model) have no parameter value
    cases = pts[["angle", "opening"]].drop_duplicates().sort_values(["opening", "angle"])
    n = len(cases)
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3.2), squeeze=False)
    censored = obs["censored"].astype(bool) if "censored" in obs else pd.Series(False, index=obs.index)
    rounds = obs["round"] if "round" in obs else pd.Series(0, index=obs.index)
    colours = plt.cm.viridis(np.linspace(0, 0.85, max(1, int(rounds.max()) + 1)))
    for ax, (a, d) in zip(axes[0], cases.itertuples(index=False)):
        here = np.isclose(obs.angle, a) & np.isclose(obs.opening, d)
        for k in sorted(set(rounds[here])):
            sel = here & (rounds == k)
            ok, cens = sel & ~censored, sel & censored
            ax.plot(obs.loc[ok, name], obs.loc[ok, "flux"], "o", ms=4, color=colours[int(k)], label=f"round {k}")
            if cens.any():
                ax.plot(obs.loc[cens, name], obs.loc[cens, "bound"], "v", ms=5, mfc="none",
                        color=colours[int(k)], label=f"round {k}, censored (bound)")
        row = pts[np.isclose(pts.angle, a) & np.isclose(pts.opening, d)].iloc[0]
        if np.isfinite(row.target):
            ax.axhline(row.target, color=COLOURS["experiment"], ls=":", lw=1, label="experiment")
            if np.isfinite(row.sigma) and np.isfinite(row.prediction) and row.prediction > 0:
                rel = row.sigma / row.prediction
                ax.axhspan(row.target * (1 - rel), row.target * (1 + rel), color="grey", alpha=0.15, lw=0)
        ax.axvspan(par.lo, par.hi, color=COLOURS["calibrated"], alpha=0.12, lw=0)
        ax.axvline(par.estimate, color=COLOURS["calibrated"], lw=1)
        if np.isfinite(row.prediction):
            ax.errorbar([par.estimate], [row.prediction], yerr=[[row.prediction - row.lo], [row.hi - row.prediction]],
                        fmt="s", ms=4, color=COLOURS["calibrated"], label="calibrated")
        if (obs[name] > 0).all() and "round" in obs:
            from matplotlib.ticker import NullFormatter

            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_title(f"θ = {a:g}°, D = {100 * d:g} cm" + ("" if row.role == "fit" else " (check)"), fontsize=9)
        ax.set_xlabel(name)
        if ax is axes[0][0]:
            ax.set_ylabel("flux (g/s)")
    labels = {}
    for ax in axes[0]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            labels.setdefault(lab, h)
    fig.tight_layout()
    fig.legend(list(labels.values()), list(labels), fontsize=7, loc="upper center", ncol=min(6, len(labels)),
               bbox_to_anchor=(0.5, 0.0))
    save(fig, outputs)
