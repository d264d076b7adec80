"""The sub-model study's figure: each variant's flux at the two angles and their ratio beside the
experiment's (``analysis.model_study``)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from .output import save  # noqa: E402


def model_study(outputs, summary):
    """Left: each variant's mean flux (g/s) at the shallow and the steep angle with its standard
    error, the experiment's lines as dotted levels; right: the steep over the shallow flux, the
    experiment's ratio as a dotted line. One row per opening."""
    t = pd.read_csv(summary)
    openings = sorted(t.opening.unique())
    fig, axes = plt.subplots(len(openings), 2, figsize=(7.5, 0.5 + 2.6 * len(openings)), squeeze=False)
    for (ax_f, ax_r), d in zip(axes, openings):
        g = t[t.opening == d].reset_index(drop=True)
        y = np.arange(len(g))[::-1]
        for col, marker, colour in (("low", "o", "tab:blue"), ("high", "s", "tab:orange")):
            angle = g[f"angle_{col}"].iloc[0]
            ax_f.errorbar(g[f"flux_{col}"], y, xerr=g[f"flux_{col}_sem"].fillna(0), fmt=marker, ms=4,
                          color=colour, label=f"θ = {angle:g}°")
            level = g[f"experiment_flux_{col}"].iloc[0]
            if np.isfinite(level):
                ax_f.axvline(level, color=colour, ls=":", lw=1)
        ax_r.errorbar(g.ratio, y, xerr=g.ratio_sem.fillna(0), fmt="D", ms=4, color="k")
        if np.isfinite(g.experiment_ratio.iloc[0]):
            ax_r.axvline(g.experiment_ratio.iloc[0], color="tab:green", ls=":", lw=1.2, label="experiment")
            ax_r.legend(fontsize=6, loc="lower right")
        for ax in (ax_f, ax_r):
            ax.set_yticks(y)
            ax.set_yticklabels(g.variant if ax is ax_f else [""] * len(g), fontsize=6)
            ax.grid(axis="x", alpha=0.3)
        ax_f.set_title(f"D = {100 * d:g} cm: flux (g/s; dotted: the experiment's lines)", fontsize=7)
        ax_r.set_title(f"θ = {g.angle_high.iloc[0]:g}° over θ = {g.angle_low.iloc[0]:g}°", fontsize=7)
        ax_f.legend(fontsize=6, loc="lower right")
    fig.tight_layout()
    save(fig, outputs)
