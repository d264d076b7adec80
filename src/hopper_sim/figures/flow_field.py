"""The flow-field figure: the run's mean velocity over its steady discharge as streamlines
(width and colour by speed, log colour scale), the thesis' six speed classes on the particles
of one frame of that window (fig. 19), and the vertical-velocity profile across the outlet."""

from __future__ import annotations

import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap, LogNorm

from ..analysis import flow_field as ff
from .output import save
from .pictures import VELOCITY_EDGES, _draw_hopper, _particles, _read_run, plt

CMAP = plt.get_cmap("viridis")
CLASS_LABELS = (["< 0.003"] + [f"{a:.3g}-{b:.3g}" for a, b in zip(VELOCITY_EDGES[:-1], VELOCITY_EDGES[1:])]
                + ["> 0.1"])


def _speed_norm(speed):
    """Log colour scale over the field's speeds (at most four decades, class edges inside)."""
    s = speed[np.isfinite(speed) & (speed > 0)]
    hi = max(float(s.max()) if s.size else 1.0, 1.5 * VELOCITY_EDGES[-1])
    lo = min(float(np.percentile(s, 2)) if s.size else 1e-3, 0.5 * VELOCITY_EDGES[0])
    return LogNorm(max(lo, hi * 1e-4), hi)


def _class_colours(norm):
    """The six classes' colours: the continuous map at each class's (log) middle, so both
    panels read alike."""
    edges = np.concatenate([[norm.vmin], VELOCITY_EDGES, [norm.vmax]])
    mids = np.sqrt(np.clip(edges[:-1], norm.vmin, None) * edges[1:])
    return ListedColormap(CMAP(norm(mids)))


def _field_panel(ax, field, norm):
    """Mean speed as a pale background, streamlines where the mean flow is faster than the
    thesis' slowest class (< 0.003 m/s: at rest), their width and colour by speed."""
    x, y = field.x.values, field.y.values
    speed = field.speed.values
    ax.pcolormesh(x, y, speed, cmap=CMAP, norm=norm, shading="nearest", alpha=0.5, rasterized=True)
    moving = np.isfinite(speed) & (speed >= VELOCITY_EDGES[0])
    vx, vy = (np.where(moving, field[v].values, np.nan) for v in ("vx", "vy"))
    lw = 0.4 + 1.8 * np.clip(norm(np.where(moving, speed, norm.vmin)), 0, 1)
    sp = ax.streamplot(x, y, vx, vy, color=np.where(moving, speed, np.nan), cmap=CMAP, norm=norm,
                       linewidth=lw, density=1.6, arrowsize=0.7)
    return sp.lines


def _frame(ds, k):
    """Time, positions (NaN where absent) and speeds of frame k."""
    t, pos, vel, ok = ff.positions_velocities(ds, [k])
    return float(t[0]), np.where(ok[0][:, None], pos[0], np.nan), np.hypot(*vel[0].T)


def _classes_panel(ax, ds, pos, speed, norm):
    cmap = _class_colours(norm)
    bounds = np.concatenate([[0.0], VELOCITY_EDGES, [100.0]])
    col = _particles(ax, pos, ds.radius.values, cmap=cmap, norm=BoundaryNorm(bounds, 6), edgecolors="0.3",
                     linewidths=0.15)
    col.set_array(speed[np.isfinite(pos[:, 0])])
    return col, bounds


def flow_field(outputs, run):
    """Mean flow field, six speed classes and outlet profile of the snapshot run."""
    ds = _read_run(run)
    field = ff.flow_field(ds)
    prof = ff.outlet_profile(ds)
    frames, _ = ff.steady_frames(ds)
    k = int(frames[frames.size // 2])
    norm = _speed_norm(field.speed.values)
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(11, 5.2), gridspec_kw=dict(width_ratios=[1, 1, 0.9]))
    t, pos, speed = _frame(ds, k)
    cfg = _draw_hopper(a1, ds, pos)
    lines = _field_panel(a1, field, norm)
    n = field.attrs["frames"]
    if field.masked.values.all():
        a1.text(0.5, 0.5, f"too few samples\n({n} frame{'s' * (n != 1)} in the window)", ha="center",
                va="center", transform=a1.transAxes, fontsize=8)
    cb = fig.colorbar(lines, ax=a1, shrink=0.7, pad=0.02)
    cb.set_label("mean speed (m/s)")
    for e in VELOCITY_EDGES:
        cb.ax.axhline(e, color="w", lw=0.6)
    few = "\nfew frames: raise output.frames_per_second" if n < 10 else ""
    a1.set_title(f"mean velocity: {n} frame{'s' * (n != 1)}, t = {field.attrs['t_start']:.2f}-"
                 f"{field.attrs['t_end']:.2f} s\nGaussian kernel, w = {100 * field.attrs['kernel_width']:.2g} cm"
                 f"{few}", fontsize=7)

    _draw_hopper(a2, ds, pos)
    col, bounds = _classes_panel(a2, ds, pos, speed, norm)
    cb2 = fig.colorbar(col, ax=a2, shrink=0.7, pad=0.02, ticks=0.5 * (bounds[:-1] + bounds[1:]))
    cb2.ax.set_yticklabels(CLASS_LABELS, fontsize=6)
    cb2.set_label("speed class (m/s)")
    a2.set_title(f"thesis' six speed classes (fig. 19), t = {t:.2f} s", fontsize=7)
    top = float(field.y.max())
    for ax in (a1, a2):
        ax.set_aspect("equal")
        ax.set_xlim(float(field.x.min()), float(field.x.max()))
        ax.set_ylim(float(field.y.min()), top)
        ax.set_xlabel("x (m)")
    a1.set_ylabel("y (m)")

    _profile_panel(a3, prof)
    fig.suptitle(f"{cfg['material']['model']}, θ = {cfg['hopper']['angle']:g}°, "
                 f"D = {100 * cfg['hopper']['opening']:g} cm, seed {cfg['seed']}; {field.attrs['window']}",
                 fontsize=8)
    fig.tight_layout()
    save(fig, outputs)


def _profile_panel(ax, prof):
    d = prof.attrs["opening"]
    x = 100 * prof.x.values
    down, spread = -prof.vy.values, prof.vy_spread.values
    ok = np.isfinite(down)
    if ok.any():
        ax.fill_between(x, down - spread, down + spread, color=CMAP(0.35), alpha=0.3, lw=0,
                        label="± spread over the window")
        ax.plot(x, down, "o-", color=CMAP(0.35), ms=3, label="mean, coarse-grained")
        centre = float(np.nanmax(down))
        xs = np.linspace(-d / 2, d / 2, 101)
        ax.plot(100 * xs, centre * np.sqrt(np.clip(1 - (2 * xs / d) ** 2, 0, None)), "k--", lw=0.8,
                label="$v_0\\sqrt{1-(2x/D)^2}$ (Janda et al. 2012)")
        ax.legend(fontsize=6, loc="lower center")
    else:
        ax.text(0.5, 0.5, "too few samples at the outlet", ha="center", transform=ax.transAxes)
    for e in (-50 * d, 50 * d):
        ax.axvline(e, color="k", lw=0.8)
    ax.set_xlim(-55 * d, 55 * d)
    ax.set_ylim(0, None)
    ax.set_xlabel("x (cm)")
    ax.set_ylabel("downward velocity $-v_y$ (m/s)")
    n = prof.attrs["frames"]
    ax.set_title(f"across the outlet (y = {100 * prof.attrs['y']:g} cm), {n} frame{'s' * (n != 1)}", fontsize=7)
