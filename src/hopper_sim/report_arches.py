"""The report's arch section (``report.write_report``): what blocks the outlet at a jam, from the
arch census tables (``analysis.arches``)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .analysis.arches import arch_summary


def _md(df: pd.DataFrame) -> str:
    if df.empty:
        return "_(none)_\n"
    return df.to_markdown(index=False, floatfmt=".3g") + "\n"


def _breaks(releases: pd.DataFrame) -> pd.DataFrame:
    """Per angle: releases that met an arch with and without a defect (largest angle above
    180°), the fraction of each that broke it, and the median energy of those that did."""
    if releases.empty:
        return pd.DataFrame()
    broke, angle = (pd.to_numeric(releases[c], errors="coerce") for c in ("broke", "max_bond_angle"))
    rel = releases[np.isfinite(broke) & np.isfinite(angle)].astype({"broke": float, "max_bond_angle": float})
    rows = []
    for (m, a), g in rel.groupby(["model", "angle"]):
        for label, part in (("≤ 180°", g[g.max_bond_angle <= 180]), ("> 180° (defect)", g[g.max_bond_angle > 180])):
            broke = part[part.broke == 1]
            rows.append({"model": m, "θ (deg)": a, "largest angle": label, "releases": len(part),
                         "broke": f"{broke.shape[0] / len(part):.2f}" if len(part) else "—",
                         "median energy that broke one (J)": f"{broke.energy.median():.3g}" if len(broke) else "—"})
    return pd.DataFrame(rows)


def arch_section(arches, releases, jamming_arches=None, jamming_walk=None) -> list[str]:
    """Markdown lines: the census' definitions, per-case arch statistics, releases against the
    largest angle, the jamming study's arches and the restricted random walk, the figures."""
    arches, releases = pd.read_csv(arches), pd.read_csv(releases)
    lines = ["## Arches: what blocks the outlet\n",
             "At every jam, before each release and when a run ends jammed, the run records the arch over "
             "the outlet (`hopper-sim arches RUN.nc` prints it): the lowest chain of load-bearing contacts "
             "whose end members touch the two sides of the outlet (To, Lai & Pak, PRL 86, 71 (2001)), "
             "traced as the lower boundary of the contact network. Span: between the end contacts with the "
             "walls. Bond angle: the angle each member forms with its two neighbours on the side of the "
             "void (Lozano et al., PRL 109, 068001 (2012)); above 180° the member is a defect, which "
             "Lozano et al. found makes an arch far easier to break by vibration. A release broke the arch "
             "if the flow resumed or the next census of the jam found other members. Definitions: "
             "`docs/arches.md`.\n"]
    summ = arch_summary(arches)
    lines.append(f"{len(arches)} jams in the grid runs, {int((arches['size'] > 0).sum())} with an arch found.\n")
    if not summ.empty:
        lines.append(_md(pd.DataFrame({
            "model": summ.model, "θ (deg)": summ.angle, "D (cm)": 100 * summ.opening, "arches": summ.jams,
            "mean members": summ["size"], "mean span/D": summ.span_over_D,
            "mean largest angle (°)": summ.max_bond_angle, "with a defect": summ.defects})))
    breaks = _breaks(releases)
    if not breaks.empty:
        lines.append("Releases against the largest angle of the arch they met:\n")
        lines.append(_md(breaks))
    lines.append("![arches](figures/arches.png)\n")
    lines.append("![photoelastic](figures/photoelastic.png) ![force chains](figures/force_chains.png)\n")
    lines.append("The photoelastic still is synthetic: each disk's isochromatic intensity under the jam "
                 "snapshot's normal forces (`hopper-sim movie RUN.nc --photoelastic --out run.mp4` makes a "
                 "movie of any run with frames).\n")
    if jamming_arches and jamming_walk:
        ja, walk = pd.read_csv(jamming_arches), pd.read_csv(jamming_walk)
        lines.append("### The jamming study's arches and the restricted random walk\n")
        found = ja[ja["size"] > 0]
        lines.append(f"{len(ja)} jams, {len(found)} with an arch"
                     + (f", {found['size'].mean():.2f} members and span/D {found.span_over_D.mean():.2f} on "
                        "average" if len(found) else "") + ". To, Lai & Pak's restricted random walk: an arch "
                     "of disks one diameter apart, step angles uniform or drawn from the measured arches' bond "
                     "inclinations, convex (no angle above 180°), closing over D/d; J = 1 − (1 − p)^m with m "
                     "attempts per discharge fitted.\n")
        lines.append(_md(walk.rename(columns={"angle": "θ (deg)"})))
        lines.append("![jamming arches](figures/jamming_arches.png)\n")
    return lines
