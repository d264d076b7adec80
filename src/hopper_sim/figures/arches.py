"""Pictures of the arch census (``analysis.arches``): what blocks the outlet at a jam.

- ``arches``: the grid's arches: size and span/D against the opening, one colour per angle, and
  the largest bond angle of the arch each release met against the energy it added, filled where
  it broke the arch;
- ``jamming_arches``: the jamming study's: the same size distribution against D/d, and To, Lai &
  Pak's restricted random walk beside the measured J(D/d);
- ``photoelastic_still``: a jam's synthetic photoelastic picture (``figures.photoelastic``) from its
  force snapshot, the arch outlined, beside the force chains (``pictures.force_chains``, which
  marks the arch with ``mark_arch``).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402
from matplotlib.collections import EllipseCollection, LineCollection  # noqa: E402

from ..io.netcdf import snapshot_positions, wall_lines  # noqa: E402
from ..io.run_checks import ARCH_VARIABLES, check_run, open_run  # noqa: E402
from .output import case_label, save  # noqa: E402


def _palette(angles):
    return dict(zip(sorted(angles), sns.color_palette("viridis", max(1, len(angles)))))


def _empty(ax, text):
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=7)


def _sizes_and_spans(ax_size, ax_span, arches, x, xlabel):
    """Arch size and span/D per case: mean and spread (points jittered), one colour per angle."""
    found = arches[arches["size"] > 0]
    if found.empty:
        _empty(ax_size, "no arch in these runs")
        _empty(ax_span, "no arch in these runs")
        return
    pal = _palette(set(found.angle))
    rng = np.random.default_rng(0)
    for a, g in found.groupby("angle"):
        xs = g[x].values
        jitter = 0.02 * (np.ptp(found[x].values) or 1.0) * rng.uniform(-1, 1, len(g))
        for ax, col in ((ax_size, "size"), (ax_span, "span_over_D")):
            ax.plot(xs + jitter, g[col], "o", ms=2.5, alpha=0.4, color=pal[a], mec="none")
            mean = g.groupby(x)[col].mean()
            ax.plot(mean.index, mean.values, "-", color=pal[a], lw=1.0, label=f"θ = {a:g}°, {len(g)} arches")
    ax_size.set_ylabel("arch members")
    ax_span.set_ylabel("span / D")
    for ax in (ax_size, ax_span):
        ax.set_xlabel(xlabel)
    ax_size.legend(fontsize=6)


def _angles_and_breaks(ax, releases):
    """Largest bond angle of the arch a release met against the energy it added; filled: broke."""
    rel = releases[np.isfinite(releases.max_bond_angle) & np.isfinite(releases.broke)] if len(releases) else releases
    if rel is None or len(rel) == 0:
        _empty(ax, "no release met an arch")
        return
    pal = _palette(set(rel.angle))
    for a, g in rel.groupby("angle"):
        broke = g.broke.values == 1
        ax.scatter(g.max_bond_angle[broke], g.energy[broke], s=9, color=pal[a], label=f"θ = {a:g}°: broke")
        ax.scatter(g.max_bond_angle[~broke], g.energy[~broke], s=9, facecolors="none", edgecolors=pal[a],
                   label=f"θ = {a:g}°: held")
    ax.axvline(180, color="0.5", lw=0.6, ls=":")
    ax.set_yscale("log")
    ax.set_xlabel("largest bond angle of the arch (°)")
    ax.set_ylabel("energy the release added (J)")
    ax.legend(fontsize=5.5)


def arches(outputs, arches, releases):
    """The grid's arches: size and span/D against D, and what broke them."""
    arches, releases = pd.read_csv(arches), pd.read_csv(releases)
    arches = arches.assign(D_cm=100 * arches.opening)
    fig, axes = plt.subplots(1, 3, figsize=(9.0, 2.9))
    _sizes_and_spans(axes[0], axes[1], arches, "D_cm", "D (cm)")
    _angles_and_breaks(axes[2], releases)
    fig.suptitle("the arch over the outlet at each jam", fontsize=8)
    fig.tight_layout()
    save(fig, outputs)


def jamming_arches(outputs, arches, walk, releases):
    """The jamming study's arches against D/d, and the restricted random walk's J(D/d)."""
    arches, walk, releases = pd.read_csv(arches), pd.read_csv(walk), pd.read_csv(releases)
    arches = arches.assign(D_over_d=arches.opening / arches.d_mean)
    fig, axes = plt.subplots(1, 3, figsize=(9.0, 2.9))
    _sizes_and_spans(axes[0], axes[1], arches, "D_over_d", "D/d")
    ax = axes[2]
    if walk.empty:
        _empty(ax, "no jam probability to compare")
    pal = _palette(set(walk.angle))
    for (m, a), g in walk.groupby(["model", "angle"]):
        g = g.sort_values("D_over_d")
        ax.plot(g.D_over_d, g.J, "o", color=pal[a], mfc="none", label=f"measured, θ = {a:g}°")
        ax.plot(g.D_over_d, g.J_uniform, "--", color=pal[a], lw=0.9,
                label=f"walk, uniform steps (m = {g.attempts_uniform.iloc[0]:.3g})")
        if np.isfinite(g.J_measured).any():
            ax.plot(g.D_over_d, g.J_measured, "-", color=pal[a], lw=0.9,
                    label=f"walk, measured steps (m = {g.attempts_measured.iloc[0]:.3g})")
    ax.set_xlabel("D/d")
    ax.set_ylabel("J")
    ax.set_ylim(-0.03, 1.03)
    ax.legend(fontsize=5.5)
    ax.set_title("To, Lai & Pak's restricted random walk", fontsize=7)
    fig.suptitle("the arches of the jamming study", fontsize=8)
    fig.tight_layout()
    save(fig, outputs)


def _jam_snapshot(paths):
    """(run file, snapshot index) of the first jam force snapshot among ``paths``, or (None, None)."""
    for p in paths:
        ds = open_run(p)
        check_run(ds, p)
        if "snapshot_kind" in ds and (ds.snapshot_kind.values == 1).any():
            return ds, int(np.flatnonzero(ds.snapshot_kind.values == 1)[0])
    return None, None


def arch_at(ds, t):
    """Member indices of the census taken at time ``t`` (s; the jam's snapshot), [] if none."""
    if any(v not in ds.variables for v in ARCH_VARIABLES):
        return []
    times = np.asarray(ds.arch_time.values, float)
    hit = np.flatnonzero(np.isclose(times, t, rtol=0, atol=1e-9))
    if hit.size == 0:
        return []
    sizes = np.asarray(ds.arch_size.values, np.int64)
    start = int(sizes[:hit[0]].sum())
    return [int(v) for v in ds.arch_member.values[start:start + sizes[hit[0]]]]


def mark_arch(ax, ds, k, pos, colour="tab:blue"):
    """Outline the members of the arch at force snapshot ``k`` (drawn at ``pos``); returns them."""
    members = arch_at(ds, float(ds.snapshot_time.values[k]))
    if members:
        r = np.asarray(ds.radius.values, float)[members]
        ax.add_collection(EllipseCollection(2 * r, 2 * r, np.zeros(len(members)), units="xy",
                                            offsets=pos[members], offset_transform=ax.transData,
                                            facecolors="none", edgecolors=colour, linewidths=1.2))
        ax.plot(pos[members, 0], pos[members, 1], "-", color=colour, lw=0.8)
    return members


def photoelastic_still(outputs, runs, fringe_value=None):
    """A jam's synthetic photoelastic picture: each disk's isochromatic intensity under the force
    snapshot's normal forces, the arch outlined (same zoom as the force-chain figure)."""
    from . import photoelastic as pe
    from ..io.netcdf import scene_of

    paths = [runs] if isinstance(runs, str) else list(runs)
    ds, k = _jam_snapshot(paths)
    fig, ax = plt.subplots(figsize=(4.5, 5))
    if ds is None:
        _empty(ax, "no jam force snapshot in these runs")
        save(fig, outputs)
        return
    cfg = scene_of(ds)
    pos = snapshot_positions(ds, k)
    radius = np.asarray(ds.radius.values, float)
    sel = ds.contact_snapshot.values == k
    fn = np.asarray(ds.contact_fn.values[sel], float)
    loads = pe.loads_per_disk(radius.size, ds.contact_i.values[sel], ds.contact_j.values[sel], fn,
                              ds.contact_x.values[sel], ds.contact_y.values[sel])
    d = cfg["hopper"]["opening"]
    view = (-6 * d, 6 * d, -1.5 * d, 10 * d)
    if fringe_value is None:
        ref = float(np.percentile(fn, pe.REFERENCE_PERCENTILE)) if fn.size else 1.0
        fringe_value = pe.fringe_value_for(ref if ref > 0 else 1.0, 2 * float(radius.mean()))
    thickness = pe.scene_material(cfg)[5]
    img, extent = pe.render(pos, radius, loads, thickness, fringe_value, view, 1000 / (12 * d))
    cmap = plt.get_cmap("gray").with_extremes(bad="black")
    ax.imshow(img, extent=extent, cmap=cmap, vmin=0, vmax=1, interpolation="nearest", origin="upper")
    ax.add_collection(LineCollection(wall_lines(ds), colors="w", linewidths=1.0))
    members = mark_arch(ax, ds, k, pos, colour="tab:red")
    ax.set_xlim(view[0], view[1])
    ax.set_ylim(view[2], view[3])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    t = float(ds.snapshot_time.values[k])
    ax.set_title(f"synthetic photoelasticity at a jam, t = {t:.2f} s\n{case_label(cfg)}; "
                 f"f_σ = {fringe_value:.3g} N/m\n"
                 + (f"arch of {len(members)} (red)" if members else "no arch found"), fontsize=8)
    save(fig, outputs)
