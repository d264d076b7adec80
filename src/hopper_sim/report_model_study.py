"""The report's sub-model section (``report.write_report``): which variant of the model moves the
angle dependence, from the sub-model study's table (``analysis.model_study``)."""

from __future__ import annotations

import numpy as np
import pandas as pd


def _pm(value, sem, fmt="{:.3g}"):
    if not np.isfinite(value):
        return "—"
    return fmt.format(value) + (f" ± {sem:.2g}" if np.isfinite(sem) else "")


def _change(x):
    return f"{100 * x:+.0f} %" if np.isfinite(x) else "—"


def model_study_section(table, config: dict) -> list[str]:
    """Markdown lines: what the study runs, one row per variant and opening (fluxes at the two
    angles with their changes against the reference, the ratio beside the experiment's), and
    the variant that comes closest to the experiment's ratio."""
    t = pd.read_csv(table)
    study = config["model_study"]
    lo, hi = t.angle_low.iloc[0], t.angle_high.iloc[0]
    lines = ["## Which sub-model moves the angle dependence\n",
             f"The same cases and seeds under {len(study['variants'])} variants of the model (`model_study:`; "
             "`snakemake -j2 model_study`): each variant's keys laid over the study's scene, the first the "
             f"reference. The experiment's Beverloo lines share one kd, so at every opening its θ = {hi:g}° "
             f"flux is its θ = {lo:g}° flux times (s_{hi:g} / s_{lo:g})^(3/2). A variant moves the angle "
             "dependence where its ratio moves towards the experiment's by more than the standard errors "
             "(over the seeds; — with one seed); one that moves both fluxes alike changes only the level.\n"]
    lines.append(pd.DataFrame({
        "variant": t.variant, "D (cm)": 100 * t.opening,
        f"flux {lo:g}° (g/s)": [_pm(m, e) for m, e in zip(t.flux_low, t.flux_low_sem)],
        f"Δ {lo:g}°": [_change(x) for x in t.flux_low_change],
        f"flux {hi:g}° (g/s)": [_pm(m, e) for m, e in zip(t.flux_high, t.flux_high_sem)],
        f"Δ {hi:g}°": [_change(x) for x in t.flux_high_change],
        f"{hi:g}° / {lo:g}°": [_pm(m, e, "{:.3f}") for m, e in zip(t.ratio, t.ratio_sem)],
        "experiment": [f"{x:.3f}" if np.isfinite(x) else "—" for x in t.experiment_ratio],
    }).to_markdown(index=False) + "\n")
    gap = (t.ratio - t.experiment_ratio).abs()
    if np.isfinite(gap).any():
        best = t.loc[gap.idxmin()]
        lines.append(f"Closest to the experiment's ratio: {best.variant} at D = {100 * best.opening:g} cm, "
                     f"{best.ratio:.3f} against {best.experiment_ratio:.3f}.\n")
    lines.append("![sub-model study](figures/model_study.png)\n")
    return lines
