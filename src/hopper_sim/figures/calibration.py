"""The calibration figure: flux^(2/3) against D per angle, the experiment's and the thesis' lines
beside our thesis-model runs and the calibrated surrogate's prediction with its 95 % band."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..analysis.reference import beverloo_reference  # noqa: E402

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
    for path in outputs:
        fig.savefig(path, dpi=160, bbox_inches="tight")
    plt.close(fig)
