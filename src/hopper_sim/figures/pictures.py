"""The campaign's figures, drawn from its tables and run files."""

from __future__ import annotations


import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402
from matplotlib.collections import EllipseCollection, LineCollection  # noqa: E402

from ..analysis.beverloo import empty_time_from_line  # noqa: E402
from ..analysis.reference import beverloo_reference, empty_time_reference  # noqa: E402
from ..analysis.tables import THESIS_PARTICLES  # noqa: E402
from ..io.netcdf import positions, scene_of, snapshot_positions, wall_lines  # noqa: E402
from ..io.run_reader import read_checked  # noqa: E402
from .output import case_label, save  # noqa: E402
from ..thesis import JAM_CLASSES, STANDARD_GRAVITY  # noqa: E402

sns.set_theme(style="ticks", context="paper")
MODEL_MARKER = {"plastic": "o", "elastic": "D", "restitution": "s"}  # thesis figs 4-8: circle / diamond
# Six velocity classes from < 0.003 to > 0.1 m/s (thesis fig. 19; inner edges log-spaced).
VELOCITY_EDGES = np.geomspace(0.003, 0.1, 5)


def _read_run(path):
    """A run file, opened and checked (one RunFileError line naming it if it is not usable)."""
    return read_checked(path)


def _jam_class_label(lo, hi):
    if lo == 0:
        return f"≤ {hi} jams"
    return f"≥ {lo}" if hi is None else f"{lo}-{hi}"


def _angle_palette(angles):
    return dict(zip(sorted(angles), sns.color_palette("viridis", len(angles))))


def _draw_hopper(ax, ds, pos):
    """The walls of the discharge as the run file has them."""
    ax.add_collection(LineCollection(wall_lines(ds), colors="k", linewidths=1.2))
    return scene_of(ds)


def _particles(ax, pos, radius, **kw):
    ok = np.isfinite(pos[:, 0])
    col = EllipseCollection(2 * radius[ok], 2 * radius[ok], np.zeros(ok.sum()), units="xy",
                            offsets=pos[ok], offset_transform=ax.transData, **kw)
    ax.add_collection(col)
    return col


def _frame_near(ds, t):
    k = int(np.argmin(np.abs(ds.time.values - t)))
    return k, float(ds.time.values[k])


def _mid_discharge_time(ds):
    ex = np.sort(ds.exit_time.values)
    return float(ex[ex.size // 3]) if ex.size else 0.0


def snapshot(outputs, run):
    """Configuration during discharge (thesis fig. 3, 9), particles coloured by size."""
    ds = _read_run(run)
    k, t = _frame_near(ds, _mid_discharge_time(ds))
    pos = positions(ds, k)
    fig, ax = plt.subplots(figsize=(4.5, 6))
    cfg = _draw_hopper(ax, ds, pos)
    r = ds.radius.values
    col = _particles(ax, pos, r, cmap="coolwarm", edgecolors="k", linewidths=0.2)
    col.set_array(2 * r[np.isfinite(pos[:, 0])] * 100)
    fig.colorbar(col, ax=ax, shrink=0.6, label="diameter (cm)")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{cfg['material']['model']}, {cfg['hopper']['angle']:g}°, D = {100 * cfg['hopper']['opening']:g} cm, "
                 f"t = {t:.2f} s")
    save(fig, outputs)


def empty_time(outputs, runs):
    """Empty time against D per angle (thesis figs. 4-8), coloured by the jam-count classes,
    with the experiment's quoted times and Beverloo line and the thesis' DEM lines."""
    runs = pd.read_csv(runs)
    angles = sorted(runs.angle.unique())
    fig, axes = plt.subplots(1, len(angles), figsize=(3.6 * len(angles), 3.4), squeeze=False)
    ref = beverloo_reference()
    quoted = empty_time_reference()
    d_line = np.linspace(2.8, 4.6, 50)
    for ax, a in zip(axes[0], angles):
        g = runs[runs.angle == a]
        scale = THESIS_PARTICLES / g.particles
        for model, gm in g.groupby("model"):
            sm = scale[gm.index]
            done = gm.emptied
            ax.scatter(100 * gm.opening[done], (gm.empty_time * sm)[done], marker=MODEL_MARKER[model],
                       facecolors="none", edgecolors=gm.jam_class[done], s=40, label=f"ours, {model}")
            ax.scatter(100 * gm.opening[~done], (gm.end_time * sm)[~done], marker="^",
                       facecolors="none", edgecolors=gm.jam_class[~done], s=40)
        for src, style in (("experiment", ":"), ("plastic", "--"), ("elastic", "-.")):
            s = ref[src]["slope_by_angle"].get(int(a)) if float(a).is_integer() else None
            if s is not None:
                ax.plot(d_line, empty_time_from_line(ref[src]["kd"], s, d_line), "k", ls=style, lw=0.8,
                        label=f"{'experiment' if src == 'experiment' else 'thesis ' + src} (Beverloo line)")
        for q in quoted:
            if q["angle_deg"] == a:
                ax.scatter([q["opening"]], [q["experiment"]], c="k", s=30, label="experiment (quoted)")
                for model in ("plastic", "elastic"):
                    ax.scatter([q["opening"]], [q[model]], marker=MODEL_MARKER[model], c="grey", s=25,
                               label=f"thesis {model} (quoted)")
        ax.set_title(f"θ = {a:g}°")
        ax.set_xlabel("D (cm)")
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        ax.yaxis.set_minor_formatter(matplotlib.ticker.ScalarFormatter())
        ax.tick_params(axis="y", which="minor", labelsize=6)
    axes[0, 0].set_ylabel(f"empty time × {THESIS_PARTICLES}/N (s)")
    handles, labels = [], []
    for ax in axes[0]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    classes = [plt.Line2D([], [], ls="", marker="s", color=c, label=_jam_class_label(lo, hi))
               for lo, hi, c in JAM_CLASSES]
    fig.legend(handles + classes + [plt.Line2D([], [], ls="", marker="^", mfc="none", color="k",
                                               label="not emptied (end time)")],
               [*labels, *(c.get_label() for c in classes), "not emptied (end time)"],
               loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=4, frameon=False, fontsize=7)
    save(fig, outputs)


def beverloo(outputs, runs, fit):
    """flux^(2/3) against D with the fitted lines (thesis figs. 10-12)."""
    runs, fit = pd.read_csv(runs), pd.read_csv(fit)
    models = sorted(runs.model.unique())
    pal = _angle_palette(set(runs.angle) | {0.0, 15.0, 60.0})
    fig, axes = plt.subplots(1, len(models), figsize=(4.2 * len(models), 3.6), squeeze=False)
    d = np.linspace(0.5, 4.7, 50)
    for ax, model in zip(axes[0], models):
        g = runs[runs.model == model]
        for a, ga in g.groupby("angle"):
            ax.scatter(100 * ga.opening, ga.thesis_flux ** (2 / 3), color=pal[a], s=20, label=f"ours {a:g}°")
        ours = fit[(fit.source == "ours") & (fit.model == model) & (fit.quantity == "thesis_flux")].dropna(subset=["slope"])
        for _, row in ours.iterrows():
            ax.plot(d, np.clip(row.slope * (d - row.kd), 0, None), color=pal[row.angle], lw=1)
        for src, style, m in (("thesis", "--", model), ("experiment", ":", "")):
            ref = fit[(fit.source == src) & (fit.model.fillna("") == m)]
            for _, row in ref.iterrows():
                ax.plot(d, np.clip(row.slope * (d - row.kd), 0, None), color=pal.get(row.angle, "grey"),
                        ls=style, lw=0.9, label=f"{src} {row.angle:g}°")
        kd = ours.kd.iloc[0] if len(ours) else np.nan
        ax.set_title(f"{model}: kd = {kd:.2f} cm (ours)")
        ax.set_xlabel("D (cm)")
        ax.set_ylabel("flux$^{2/3}$ ((g/s)$^{2/3}$)")
        ax.set_xlim(0, 4.7)
        ax.set_ylim(0, None)
        ax.legend(fontsize=6, ncol=2)
    save(fig, outputs)


def survival(outputs, curve, tau):
    """Kaplan-Meier survival of flow intervals with its 95 % band and exp(-t/tau) (figs. 13-15)."""
    curve, tau = pd.read_csv(curve), pd.read_csv(tau)
    fig, ax = plt.subplots(figsize=(4.5, 3.4))
    studies = list(dict.fromkeys(curve.study))
    pal = dict(zip(studies, sns.color_palette("deep", max(1, len(studies)))))
    for st in studies:
        c = curve[curve.study == st]
        ax.step(c.time, c.survival, where="post", color=pal[st], label=f"{st} (Kaplan-Meier)")
        ax.fill_between(c.time, c.low, c.high, step="post", color=pal[st], alpha=0.25, lw=0)
        row = tau[tau.study == st].iloc[0]
        if np.isfinite(row.tau):
            t = np.linspace(0, c.time.max(), 100)
            ax.plot(t, np.exp(-t / row.tau), ls="--", color=pal[st],
                    label=f"exp(-t/τ), τ = {row.tau:.2f} s [{row.tau_lo:.2f}, {row.tau_hi:.2f}], {int(row.jams)} jams")
    if not studies:
        ax.text(0.5, 0.5, "no survival study in this preset", ha="center", transform=ax.transAxes)
    ax.set_yscale("log")
    ax.set_xlabel("flow time since restart (s)")
    ax.set_ylabel("survival probability $P_s(t)$")
    ax.legend(fontsize=6)
    save(fig, outputs)


def tau(outputs, tau, law, laws=None):
    """tau against D per angle and model, with the eq. 4.5 law fitted where possible."""
    _draw_tau(outputs, tau, law, laws, title="mean flow time between jams (▲: no jam, lower bound)")


def _draw_tau(outputs, tau, law, laws, title):
    tau_df, law = pd.read_csv(tau), pd.read_csv(law)
    laws = pd.read_csv(laws) if laws is not None else None
    grid = tau_df[tau_df.study.isna() | (tau_df.study == "")]
    fig, ax = plt.subplots(figsize=(4.5, 3.4))
    pal = _angle_palette(set(grid.angle))
    for (a, m), g in grid.groupby(["angle", "model"]):
        ok = np.isfinite(g.tau)
        hi = np.where(np.isfinite(g.tau_hi), g.tau_hi, 10 * g.tau_lo.max())
        lo_err = np.where(ok, g.tau - g.tau_lo, 0)
        hi_err = np.where(ok, hi - g.tau, 0)
        ax.errorbar(100 * g.opening[ok], g.tau[ok], yerr=[lo_err[ok], hi_err[ok]], fmt=MODEL_MARKER[m],
                    mfc="none", color=pal[a], capsize=2, label=f"{m} {a:g}°")
        ax.scatter(100 * g.opening[~ok], g.tau_lo[~ok], marker="^", color=pal[a], s=15)
        fit = law[(law.angle == a) & (law.model == m)]
        if len(fit) and np.isfinite(fit.alpha.iloc[0]):
            f = fit.iloc[0]
            d = np.linspace(g.opening.min(), g.opening.max(), 50)
            ax.plot(100 * d, f.prefactor * np.sqrt(f.d / STANDARD_GRAVITY) * ((d - f.kd) / f.d) ** f.alpha, color=pal[a],
                    ls="--", lw=0.8, label=f"eq. 4.5 least squares, α = {f.alpha:.1f}")
        if laws is not None:
            _ml_law_lines(ax, laws, "tau", a, m, g.opening, pal[a])
    ax.set_yscale("log")
    ax.set_xlabel("D (cm)")
    ax.set_ylabel("τ (s)")
    ax.set_title(title, fontsize=8)
    ax.legend(fontsize=5)
    save(fig, outputs)


def jamming_tau(outputs, tau, law, laws=None):
    """The jamming study's tau: its runs end at their first jam, so tau is the mean time to it."""
    _draw_tau(outputs, tau, law, laws, title="mean flow time to the first jam (▲: no jam, lower bound)")


ML_LAW_STYLE = {"power": ("-", "ML power law"), "exponential k=2": (":", "ML exp(C (D/d)²)")}


def _ml_law_lines(ax, laws, quantity, angle, model, openings, colour):
    """The maximum-likelihood power law and exp(C (D/d)^2) of one angle and model, over its openings."""
    from ..analysis.flow_laws import mean_of

    rows = laws[(laws.quantity == quantity) & np.isclose(laws.angle, angle) & (laws.model == model)
                & laws.note.fillna("").eq("")]
    d = np.linspace(openings.min(), openings.max(), 60)
    for _, r in rows.iterrows():
        if r.law not in ML_LAW_STYLE:
            continue
        ls, name = ML_LAW_STYLE[r.law]
        values = {p: r[p] for p in ("A", "alpha", "mu0", "C", "k")}
        mean = mean_of(r.law, "time" if quantity == "tau" else "count", values, dict(kd=r.kd, d=r.d), d)
        shape = (f"α = {r.alpha:.2g}" if r.law == "power" else f"C = {r.C:.2g}")
        ax.plot(100 * d, mean, color=colour, ls=ls, lw=1.0,
                label=f"{name} {model} {angle:g}°, {shape}, ΔAIC = {r.delta_aic:.1f}")


def mean_avalanche(outputs, tau, laws):
    """<s>, the mean number of particles discharged between jams, against D with both ML laws."""
    tau_df, laws = pd.read_csv(tau), pd.read_csv(laws)
    grid = tau_df[tau_df.study.isna() | (tau_df.study == "")]
    fig, ax = plt.subplots(figsize=(4.5, 3.4))
    pal = _angle_palette(set(grid.angle))
    for (a, m), g in grid.groupby(["angle", "model"]):
        ok = np.isfinite(g.s_mean)
        hi = np.where(np.isfinite(g.s_hi), g.s_hi, g.s_lo)
        ax.errorbar(100 * g.opening[ok], g.s_mean[ok], yerr=[(g.s_mean - g.s_lo)[ok], (hi - g.s_mean)[ok]],
                    fmt=MODEL_MARKER[m], mfc="none", color=pal[a], capsize=2, label=f"{m} {a:g}°")
        ax.scatter(100 * g.opening[~ok], g.s_lo[~ok], marker="^", color=pal[a], s=15)
        _ml_law_lines(ax, laws, "s", a, m, g.opening, pal[a])
    ax.set_yscale("log")
    ax.set_xlabel("D (cm)")
    ax.set_ylabel("⟨s⟩ (particles)")
    ax.set_title("mean avalanche between jams (▲: no jam, lower bound)", fontsize=8)
    ax.legend(fontsize=5)
    save(fig, outputs)


def avalanche_sizes(outputs, curve, tail):
    """Kaplan-Meier P(S > s) of avalanche sizes per case, log axis, with the fitted geometric tail."""
    from ..analysis.avalanches import tail_line

    curve, tail = pd.read_csv(curve), pd.read_csv(tail)
    fig, ax = plt.subplots(figsize=(4.5, 3.4))
    cases = tail[tail.jams >= 3]  # a curve of fewer jams says little
    pal = dict(zip(range(len(cases)), sns.color_palette("deep", max(1, len(cases)))))
    for i, (_, t) in enumerate(cases.iterrows()):
        c = curve[np.isclose(curve.angle, t.angle) & np.isclose(curve.opening, t.opening) & (curve.model == t.model)]
        c = c[c.survival > 0]
        label = f"{t.model} {t.angle:g}°, D = {100 * t.opening:g} cm, {int(t.jams)} jams"
        ax.step(c["size"], c.survival, where="post", color=pal[i], label=label)
        ax.fill_between(c["size"], c.low, c.high, step="post", color=pal[i], alpha=0.2, lw=0)
        if np.isfinite(t.mean_excess) and t.tail_jams > 0:
            s = np.linspace(t.s_min, max(t.s_min + 1, c["size"].max()), 50)
            ax.plot(s, tail_line(t, s), ls="--", color=pal[i], lw=0.9,
                    label=f"tail: mean excess {t.mean_excess:.3g} [{t.mean_excess_lo:.3g}, {t.mean_excess_hi:.3g}]")
    if not len(cases):
        ax.text(0.5, 0.5, "no case with 3 or more jams in this preset", ha="center", transform=ax.transAxes)
    ax.set_yscale("log")
    ax.set_xlabel("avalanche size s (particles between jams)")
    ax.set_ylabel("P(S > s)")
    ax.legend(fontsize=5)
    save(fig, outputs)


def jam_probability(outputs, table):
    """J(D/d) with Wilson 95 % intervals, one panel per angle."""
    table = pd.read_csv(table)
    angles = sorted(set(table.angle))
    fig, axes = plt.subplots(1, max(1, len(angles)), figsize=(2.6 * max(1, len(angles)), 3.0),
                             sharey=True, squeeze=False)
    pal = _angle_palette(angles)
    for ax, a in zip(axes[0], angles):
        for m, g in table[table.angle == a].groupby("model"):
            g = g.sort_values("D_over_d")
            ax.errorbar(g.D_over_d, g.J, yerr=[g.J - g.J_lo, g.J_hi - g.J], fmt=MODEL_MARKER[m] + "-",
                        mfc="none", color=pal[a], capsize=2, lw=0.8, label=f"{m}, {int(g.runs.max())} runs each")
        ax.set_title(f"θ = {a:g}°", fontsize=8)
        ax.set_xlabel("D/d")
        ax.set_ylim(-0.03, 1.03)
        ax.legend(fontsize=6)
    axes[0][0].set_ylabel("J: jammed before emptying")
    save(fig, outputs)


def release_study(outputs, runs, summary):
    """Empty time per run under each release policy, one panel per case, mean jams above."""
    runs, summary = pd.read_csv(runs), pd.read_csv(summary)
    cases = list(summary[["angle", "opening", "model"]].drop_duplicates().itertuples(index=False))
    order = list(dict.fromkeys(summary.release))
    fig, axes = plt.subplots(1, max(1, len(cases)), figsize=(2.4 * max(1, len(cases)), 3.4), sharey=True,
                             squeeze=False)
    colours = plt.cm.viridis(np.linspace(0.1, 0.85, len(order)))
    for ax, (a, d, m) in zip(axes[0], cases):
        case = (runs.angle == a) & (runs.opening == d) & (runs.model == m)
        for k, name in enumerate(order):
            g = runs[case & (runs.release == name)]
            ok = g[g.emptied]
            ax.plot(np.full(len(ok), k) + np.linspace(-0.15, 0.15, max(len(ok), 1))[:len(ok)], ok.empty_time,
                    "o", mfc="none", color=colours[k], ms=4)
            row = summary[(summary.angle == a) & (summary.opening == d) & (summary.model == m)
                          & (summary.release == name)]
            if len(row) and np.isfinite(row.empty_time.iloc[0]):
                ax.hlines(row.empty_time.iloc[0], k - 0.3, k + 0.3, color=colours[k], lw=1.5)
                ax.annotate(f"{row.jams.iloc[0]:.1f}", (k, row.empty_time.iloc[0]), xytext=(0, 8),
                            textcoords="offset points", ha="center", fontsize=6)
            jammed = int((g.status == "jammed").sum())
            if jammed:
                ax.annotate(f"{jammed} jammed", (k, 0), xycoords=("data", "axes fraction"), ha="center",
                            va="bottom", fontsize=6, color="tab:red")
        ax.set_xticks(range(len(order)))
        ax.set_xticklabels([f"{k + 1}" for k in range(len(order))], fontsize=7)
        ax.set_title(f"θ = {a:g}°, D = {100 * d:g} cm, {m}", fontsize=7)
        ax.set_xlabel("release policy")
    axes[0][0].set_ylabel("empty time (s)")
    fig.text(0.01, 0.0, "  ".join(f"{k + 1}: {name}" for k, name in enumerate(order)), fontsize=5.5, va="bottom")
    fig.subplots_adjust(bottom=0.26)
    save(fig, outputs)


def force_chains(outputs, runs):
    """Contact normal forces at a jam as a network (thesis fig. 17)."""
    paths = [runs] if isinstance(runs, str) else list(runs)
    chosen, k, kind = None, None, "flow"
    for p in paths:
        ds = _read_run(p)
        if "snapshot_kind" in ds and (ds.snapshot_kind.values == 1).any():
            chosen, k, kind = ds, int(np.flatnonzero(ds.snapshot_kind.values == 1)[0]), "jam"
            break
        if chosen is None and "snapshot_kind" in ds:
            chosen, k = ds, 0
    fig, ax = plt.subplots(figsize=(4.5, 5))
    if chosen is None:
        ax.text(0.5, 0.5, "no force snapshot in these runs", ha="center", transform=ax.transAxes)
        save(fig, outputs)
        return
    ds = chosen
    pos = snapshot_positions(ds, k)
    cfg = _draw_hopper(ax, ds, pos)
    _particles(ax, pos, ds.radius.values, facecolors="0.85", edgecolors="0.6", linewidths=0.2)
    sel = ds.contact_snapshot.values == k
    i, j, fn = ds.contact_i.values[sel], ds.contact_j.values[sel], ds.contact_fn.values[sel]
    cx, cy = ds.contact_x.values[sel], ds.contact_y.values[sel]
    a = pos[i]
    b = np.where((j >= 0)[:, None], pos[np.clip(j, 0, None)], np.stack([cx, cy], 1))
    mean = fn.mean() if fn.size else 1.0
    top = fn.max() if fn.size else 1.0
    ax.add_collection(LineCollection(np.stack([a, b], 1), linewidths=0.2 + 3.0 * fn / top,
                                     colors="tab:red"))
    from .arches import mark_arch  # the arch census' members, outlined (figures.arches)

    arch = mark_arch(ax, ds, k, pos)
    # Zoom on the outlet region, where the arch is.
    d = cfg["hopper"]["opening"]
    ax.set_xlim(-6 * d, 6 * d)
    ax.set_ylim(-1.5 * d, 10 * d)
    ax.set_aspect("equal")
    t = float(ds.snapshot_time.values[k])
    ax.set_title(f"normal forces {'at a jam' if kind == 'jam' else 'while flowing'}, t = {t:.2f} s\n"
                 f"{case_label(cfg)}"
                 f"\nline width ∝ F_n (mean {mean:.3g} N, max {top:.3g} N)"
                 + (f"; the arch of {len(arch)} outlined in blue" if arch else ""), fontsize=8)
    save(fig, outputs)


def work_precision(collisions: pd.DataFrame, discharge: pd.DataFrame, outputs):
    """Error against wall time for each integrator and time-step safety fraction."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(8.5, 3.6))
    styles = {"verlet": dict(color="tab:blue", marker="o"), "verlet_predicted": dict(color="tab:green", marker="^"),
              "euler": dict(color="tab:red", marker="s")}
    quantity = {"err_restitution": "-", "err_contact_time": "--", "err_max_overlap": ":"}
    col = collisions[collisions.stable.astype(bool)]
    for integ, g in col.groupby("integrator"):
        agg = g.groupby("safety").agg(wall=("wall_time", "sum"), **{q: (q, "max") for q in quantity})
        for q, ls in quantity.items():
            a1.plot(agg.wall, agg[q], ls=ls, label=f"{integ}: {q[4:].replace('_', ' ')}", **styles[integ])
        for s, row in agg.iterrows():
            a1.annotate(f"{s:g}", (row.wall, row.err_restitution), fontsize=5, xytext=(2, 2),
                        textcoords="offset points")
    a1.axhline(0.01, color="k", lw=0.6)
    a1.set(xscale="log", yscale="log", xlabel="wall time of the collision set (s)",
           ylabel="worst relative error", title="binary collision vs closed forms")
    a1.legend(fontsize=5)
    for integ, g in discharge.groupby("integrator"):
        g = g[g.stable.astype(bool) & ~g.get("is_reference", False).astype(bool)].sort_values("wall_time")
        if g.empty:
            continue
        a2.plot(g.wall_time, g.dt_error, label=f"{integ}: time-step error", **styles[integ])
        a2.plot(g.wall_time, g.stat_error, ls="--", color=styles[integ]["color"], lw=0.8,
                label=f"{integ}: seed-to-seed standard error")
        for _, row in g.iterrows():
            a2.annotate(f"{row.safety:g}", (row.wall_time, row.dt_error), fontsize=5, xytext=(2, 2),
                        textcoords="offset points")
    a2.set(xscale="log", yscale="log", xlabel="wall time per run (s)", ylabel="relative error",
           title="steady discharge rate vs fine-dt reference")
    for axis in (a2.xaxis, a2.yaxis):
        axis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        axis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    a2.legend(fontsize=5)
    fig.suptitle("labels: time-step safety fraction", fontsize=7)
    save(fig, outputs)
