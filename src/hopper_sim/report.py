"""results/<preset>/report.md: what was run, what came out, beside the experiment and the thesis."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from . import campaign
from . import materials as mat
from .analysis.reference import empty_time_reference, thesis_values
from .analysis.tables import THESIS_PARTICLES
from .io.run_checks import snakemake_command
from .thesis import TOTAL_MASS_G


def _make(config: dict, target: str) -> str:
    """The command that makes ``target`` of this preset: with its --configfile (a bare
    ``snakemake -j2 TARGET`` would make the default preset's)."""
    return snakemake_command(config.get("preset", {}).get("name", "quick"), target)


def _md(df: pd.DataFrame, floatfmt=".4g") -> str:
    if df.empty:
        return "_(none)_\n"
    return df.to_markdown(index=False, floatfmt=floatfmt) + "\n"


def _ci(v, lo, hi, f="{:.3g}"):
    if not np.isfinite(v):
        return "—"
    if not np.isfinite(lo):
        return f.format(v)  # a published value, no interval
    hi_s = "∞" if not np.isfinite(hi) else f.format(hi)
    return f"{f.format(v)} [{f.format(lo)}, {hi_s}]"


def per_core_throughput(runs: pd.DataFrame) -> float:
    """Median particle-steps per second per core of a runs table (threads scale at ~0.9)."""
    return float((runs.particle_steps_per_second / runs.threads ** 0.9).median())


def cost_basis(runs: pd.DataFrame, full: pd.DataFrame | None = None) -> tuple[float, str]:
    """The throughput to scale the full study's cost by, and what it was measured on: the
    full-size runs where the preset has them (the full study's runs are that size; small fills
    pay more per particle-step for the fill and the per-call work), else the preset's runs."""
    if full is not None and len(full):
        per_core = per_core_throughput(full)
        return per_core, f"the full-size runs, {per_core / 1e6:.2f} million particle-steps per second per core"
    return per_core_throughput(runs), "this preset's runs"


def scheduled_fraction(*runs_tables) -> pd.DataFrame:
    """Per angle: the particle-steps this preset's runs took (their throughput times their wall
    time) over what the scheduling estimate gave them (``campaign.scheduled_particle_steps``: every
    particle for the fill and twice the Beverloo discharge, a generous bound for a job's time
    limit). Columns angle, runs, fraction (summed over the runs, so long runs weigh most), and the
    largest fraction of one run."""
    frames = [t for t in runs_tables if t is not None and len(t)]
    if not frames:
        return pd.DataFrame(columns=["angle", "runs", "fraction", "largest"])
    r = pd.concat(frames, ignore_index=True)
    took = r.particle_steps_per_second * r.wall_time
    bound = np.array([campaign.scheduled_particle_steps(int(n), float(d), float(dt))
                      for n, d, dt in zip(r.particles, r.opening, r.dt)])
    g = pd.DataFrame({"angle": r.angle.astype(float), "took": took, "bound": bound, "ratio": took / bound})
    out = g.groupby("angle").agg(runs=("ratio", "size"), took=("took", "sum"), bound=("bound", "sum"),
                                 largest=("ratio", "max")).reset_index()
    out["fraction"] = out.took / out.bound
    return out[["angle", "runs", "fraction", "largest"]]


def full_study_cost(cost: pd.DataFrame, throughput: float, fraction: pd.DataFrame | None = None) -> dict:
    """Core-hours of a preset from its cost table (``campaign.study_cost``: runs and scheduled
    particle-steps per part and angle) at a measured throughput (particle-steps per second per
    core): the scheduling bound, and where ``fraction`` (``scheduled_fraction``) is given, the
    expected cost: each angle's steps times the fraction measured at the nearest angle (the
    larger of two equally near), as the runs' own discharge and jams took them."""
    total = float(cost.particle_steps.sum())
    out = {"runs": int(cost.runs.sum()), "grid_runs": int(cost.runs[cost.part == "grid"].sum()),
           "particle_steps": total, "core_hours": total / throughput / 3600}
    if fraction is not None and len(fraction) and "angle" in cost:
        known = fraction.set_index("angle").fraction

        def nearest(a):
            if not np.isfinite(a):
                return float(known.max())
            gap = np.abs(known.index.to_numpy(float) - a)
            return float(known[gap <= gap.min() + 1e-9].max())
        steps = float(sum(p * nearest(a) for a, p in zip(cost.angle, cost.particle_steps)))
        out.update(expected_particle_steps=steps, expected_core_hours=steps / throughput / 3600)
    return out


def plastic_overlap_depths(scene, yield_force, depths=(0.1, 0.3)):
    """Loads (N) at which a pair of the smallest particles, pressed quasi-statically, sinks to
    each depth (fraction of the radius) on the Thornton & Ning plastic branch; and alpha_y/r."""
    m = scene["material"]
    r = min(scene["particles"]["diameters"]) / 2
    kn = 4.0 / 3.0 * mat.effective_modulus(m["youngs"], m["poisson"], m["youngs"], m["poisson"]) \
        * math.sqrt(r / 2)
    alpha_y = (yield_force / kn) ** (2.0 / 3.0)
    k_y = 1.5 * yield_force / alpha_y
    return alpha_y / r, {d: yield_force + k_y * (d * r - alpha_y) for d in depths}


def deep_overlap_section(runs: pd.DataFrame, scene: dict) -> list[str]:
    """How deep the contacts went, per model, and what that says about the plastic law's F_y."""
    lines = ["## How deep the contacts go\n",
             "Overlap over the smaller radius: the deepest of each run (fill included), and the most "
             "contacts deeper than 10 % at one step. A run stops only on numerical runaway (a deep "
             "contact still closing by a tenth of a radius per contact time) or past 0.9 of a radius; "
             "a contact that flattens slowly under the bed's weight is the law's own answer.\n"]
    cols = {"max_overlap_ratio": ["max", "median"], "deep_contacts_max": ["max", "median"]}
    if "deep_contacts_max" not in runs:
        cols.pop("deep_contacts_max")
    table = runs.groupby("model").agg(cols)
    table.columns = [f"{a} ({b})" for a, b in table.columns]
    lines.append(_md(table.reset_index(), floatfmt=".3g"))
    plastic = runs[runs.model == "plastic"]
    if len(plastic) and "yield_force" in plastic and np.isfinite(plastic.yield_force).any():
        fy = float(plastic.yield_force.dropna().iloc[0])
        ratio_y, loads = plastic_overlap_depths(scene, fy)
        deep = int(np.nanmax(plastic.deep_contacts_max)) if "deep_contacts_max" in plastic else 0
        p = scene["particles"]
        weights = ""
        if p["density"] is not None and p["shape"] == "sphere":
            bead = 4.0 / 3.0 * math.pi * (min(p["diameters"]) / 2) ** 3 * p["density"] * 9.81
            weights = (f" Any contact carrying more than F_y, the weight of about {fy / bead:.0f} "
                       f"small beads, is on the plastic branch.")
        heaviest = ""
        if "max_contact_force" in plastic and np.isfinite(plastic.max_contact_force).any():
            heaviest = (f" The heaviest contact in these runs' force snapshots carried "
                        f"{plastic.max_contact_force.max():.2g} N.")
        lines.append(
            f"What it means for the plastic law: F_y = {fy:.3g} N (from the restitution target) yields "
            f"at an overlap of {100 * ratio_y:.2g} % of the small radius; past it the law's plastic "
            f"branch is soft (k_y = 1.5 F_y/α_y), so a pair of small beads carrying "
            f"{loads[0.1]:.2g} N sinks to 10 % of its radius and one carrying {loads[0.3]:.2g} N to "
            f"30 %.{heaviest} In these runs up to {deep} contacts at a time were deeper than "
            f"10 %, outside the small-strain range that Hertz and Thornton & Ning assume "
            f"(α ≪ R); a taller bed loads its contacts more (the full-size thesis bed has "
            f"hundreds: `benchmarks/thesis_cases.py`, docs/model.md#overlaps).{weights} A yield force chosen to give e = 0.7 at 0.5 m/s "
            f"says nothing about static loads: the thesis' F_y makes the bed plastically flattened "
            f"wherever it is loaded, not only where grains collide.\n")
    return lines


LAW_TEXT = {"power": "A (d/g)^½ [(D − kd)/d]^α", "exponential k=2": "μ0 exp(C (D/d)²)",
            "exponential k free": "μ0 exp(C (D/d)^k)"}
QUANTITY_TEXT = {"tau": "τ (s)", "s": "⟨s⟩ (particles)"}


def _law_text(law, quantity):
    text = LAW_TEXT.get(law, law)
    return text.replace("(d/g)^½ ", "") if quantity == "s" else text  # <s> is a number of particles


def _law_parameters(r) -> str:
    names = ["A", "alpha"] if r.law == "power" else ["mu0", "C"] + (["k"] if r.law == "exponential k free" else [])
    shown = {"alpha": "α", "mu0": "μ0"}
    return "; ".join(f"{shown.get(p, p)} = {_ci(r[p], r[p + '_lo'], r[p + '_hi'])}" for p in names)


def flow_law_section(laws: pd.DataFrame, tau: pd.DataFrame, heading="### τ(D) and ⟨s⟩(D): the thesis' "
                     "power law against the exponential law", figure="mean_avalanche",
                     method=True) -> list[str]:
    """Both laws of tau(D) and <s>(D) by maximum likelihood, and how they compare (``method``:
    with the paragraph on how they are fitted)."""
    lines = [heading + "\n"]
    method_text = ("Maximum likelihood on the pooled flow intervals of each case (one opening), the "
                   "censored last interval of each run included: exponential survival of the flow time "
                   "with mean τ(D), and a geometric number of particles between jams (a constant chance of "
                   "a clog after each particle) with mean ⟨s⟩(D). Laws: the thesis' eq. 4.5, "
                   "τ = A (d/g)^½ [(D − kd)/d]^α (for ⟨s⟩ without (d/g)^½; kd from the model's Beverloo "
                   "fit and d the mean diameter, both fixed), against Thomas & Durian's (2015) "
                   "μ0 exp(C (D/d)^k) with k = 2, the dimension, and with k free. 95 % intervals are "
                   "profile-likelihood intervals (∞: the data do not bound that end; a free k is searched "
                   "within 0.25–8, and with k free only k has an interval: μ0 and C are its best values "
                   "at k̂). ΔAIC is against the best law of the same quantity, angle and model "
                   "(kd is not counted as a parameter); the weight is Akaike's; the likelihood ratio tests "
                   "k = 2 within the free-k law (χ², 1 degree of freedom). Per case, ⟨s⟩ [95 %]: "
                   "geometric maximum likelihood with a profile interval.\n")
    if method:
        lines.append(method_text)
    grid = tau[tau.study.isna() | (tau.study == "")]
    if "s_mean" in grid:
        lines.append(_md(pd.DataFrame({
            "model": grid.model, "θ (deg)": grid.angle, "D (cm)": 100 * grid.opening, "jams": grid.jams,
            "particles": grid.particles,
            "⟨s⟩ [95 %]": [_ci(a, b, c) for a, b, c in zip(grid.s_mean, grid.s_lo, grid.s_hi)]})))
    fitted = laws[laws.note.fillna("").eq("")]
    if len(fitted):
        lines.append(_md(pd.DataFrame({
            "quantity": fitted.quantity.map(QUANTITY_TEXT), "model": fitted.model, "θ (deg)": fitted.angle,
            "law": [_law_text(a, q) for a, q in zip(fitted.law, fitted.quantity)], "openings": fitted.openings,
            "jams": fitted.jams, "parameters [95 %]": [_law_parameters(r) for _, r in fitted.iterrows()],
            "log L": fitted.loglik.round(2), "ΔAIC": fitted.delta_aic.round(2),
            "weight": fitted.weight.round(3),
            "LR vs k = 2 (p)": [f"{a:.2f} ({b:.2g})" if np.isfinite(a) else "" for a, b in
                                zip(fitted.lr_statistic, fitted.lr_p_value)]})))
        best = []
        for (q, a, m), g in fitted.groupby(["quantity", "angle", "model"]):
            two = g[g.law.isin(["power", "exponential k=2"])]
            if len(two) == 2:
                win = two.sort_values("aic").iloc[0]
                gap = float(two.aic.max() - two.aic.min())
                strength = "clearly" if gap > 10 else ("somewhat" if gap > 2 else "not distinguishably")
                best.append(f"{QUANTITY_TEXT[q]} {m} {a:g}°: {_law_text(win.law, q)} is {strength} "
                            f"better (ΔAIC = {gap:.1f})")
        if best:
            lines.append("Power law against exp(C (D/d)²), same number of parameters: " + "; ".join(best) + ".\n")
    else:
        lines.append("No law could be fitted on these runs (the reasons follow); a preset's jamming "
                     "study, where it has one, fits both to its own runs below.\n")
    failed = laws[laws.note.fillna("").ne("")]
    if len(failed):  # one line per reason, not per law
        lines.append("Not fitted: " + "; ".join(
            f"{m} {a:g}° ({', '.join(dict.fromkeys(QUANTITY_TEXT.get(q, q) for q in g.quantity))}: "
            f"{', '.join(dict.fromkeys(g.law))}): {note}"
            for (m, a, note), g in failed.groupby(["model", "angle", "note"], sort=False)) + ".\n")
    lines.append(f"![mean avalanche](figures/{figure}.png)\n")
    return lines


def avalanche_section(tail: pd.DataFrame) -> list[str]:
    """Avalanche-size distributions and their exponential tails."""
    lines = ["### Avalanche sizes\n",
             "An avalanche is the number of particles that left from a restart (t = 0, or the kick or tap "
             "after which particles left again) to the next jam, which is timed at its last exit; "
             "so every exit belongs to one avalanche. The last avalanche of a run that emptied (with "
             "the particles still falling below the outlet once the top-most has passed it) or "
             "reached its maximum time is right-censored. The figure shows Kaplan-Meier's P(S > s) "
             "per case pooled over seeds (cases with 3 jams or more), and the geometric tail "
             "P(S > s) ∝ q^(s − s_min), q = m/(1 + m), fitted by maximum likelihood to the sizes at "
             "or above the case's median observed size s_min (censored ones among them), with a "
             "profile-likelihood 95 % interval for the mean excess m.\n"]
    shown = tail[tail.jams > 0]
    lines.append(_md(pd.DataFrame({
        "model": shown.model, "θ (deg)": shown.angle, "D (cm)": 100 * shown.opening,
        "avalanches": shown.avalanches, "jams": shown.jams, "mean size": shown.mean_size.round(1),
        "s_min": shown.s_min, "tail (jams)": [f"{int(a)} ({int(b)})" for a, b in zip(shown.tail_size, shown.tail_jams)],
        "tail mean excess m [95 %]": [_ci(a, b, c) for a, b, c in
                                      zip(shown.mean_excess, shown.mean_excess_lo, shown.mean_excess_hi)]})))
    lines.append("![avalanche sizes](figures/avalanche_sizes.png)\n")
    return lines


def jamming_law_section(laws: pd.DataFrame, tau: pd.DataFrame) -> list[str]:
    """The two laws on the jamming study's runs: flow time and particles to the first jam."""
    lines = ["### τ(D/d) and ⟨s⟩(D/d) to the first jam: power law against exponential\n",
             "The same fits on the jamming study's runs, where each run gives one interval: from "
             "the release to its first jam (observed) or to the empty time (censored), in seconds "
             "and in particles. kd of the power law comes from a Beverloo fit to these runs' own "
             "steady rates (`tables/jamming_beverloo.csv`).\n"]
    grid = tau[tau.study.isna() | (tau.study == "")]
    lines.append(_md(pd.DataFrame({
        "θ (deg)": grid.angle, "D (cm)": 100 * grid.opening, "runs": grid.runs, "jams": grid.jams,
        "τ (s) [95 %]": [_ci(a, b, c) for a, b, c in zip(grid.tau, grid.tau_lo, grid.tau_hi)]})))
    lines.extend(flow_law_section(laws, tau, heading="", figure="jamming_mean_avalanche", method=False)[1:])
    lines.append("![tau to the first jam](figures/jamming_tau.png)\n")
    return lines


def jam_probability_section(table: pd.DataFrame, config: dict) -> list[str]:
    """J(D/d) of the jamming study: how it was run and counted, the table, the figure, its cost."""
    study = config["jamming"]
    run = campaign.jamming_runs(config)[0]
    scene = campaign.jamming_scene(config, run)
    p = scene["particles"]
    lines = ["## Jam probability J(D/d)\n",
             f"Small discharges run for this alone (`{_make(config, 'jamming')}`): {p['count']} "
             f"{'monodisperse ' if len(p['diameters']) == 1 else ''}{p['shape']}s of d = "
             f"{', '.join(f'{1000 * x:g}' for x in p['diameters'])} mm, container "
             f"{100 * scene['container']['width']:g} × {100 * scene['container']['height']:g} cm, "
             f"{scene['material']['model']}, at θ = {', '.join(f'{a:g}' for a in study['angles'])}° and "
             f"D/d = {', '.join(f'{r:g}' for r in study['openings_over_d'])}, "
             f"{int(table.runs.max())} seeds each. A run counts as jammed if its flow stopped in a jam "
             "(no exit for `jam.window` s and the particles near the outlet at rest) before the hopper "
             "emptied: the first jam decides, whatever a release (kick or tap) did after it. A run "
             "that neither jammed nor emptied by `time.max_time` is undecided and left out of J. Intervals: "
             "Wilson 95 % (scipy.stats.binomtest).\n"]
    lines.append(_md(pd.DataFrame({
        "model": table.model, "θ (deg)": table.angle, "D/d": table.D_over_d.round(3),
        "D (cm)": 100 * table.opening, "runs": table.runs, "jammed": table.jammed,
        "emptied": table.emptied, "undecided": table.undecided,
        "J [95 %]": [f"{j:.2f} [{lo:.2f}, {hi:.2f}]" if np.isfinite(j) else "—"
                     for j, lo, hi in zip(table.J, table.J_lo, table.J_hi)]})))
    lines.append(f"Cost: {len(campaign.jamming_runs(config))} runs, "
                 f"{table.wall_time.sum() / 60:.1f} min of simulation wall time in all (job time, summed).\n")
    lines.append("![jam probability](figures/jam_probability.png)\n")
    return lines


def box_against_full_size(full: pd.DataFrame, grid: pd.DataFrame) -> pd.DataFrame:
    """Per case and model of the full-size study that the grid also runs: the full-size runs'
    whole-discharge flux (fill over empty time, what the experiment measures) and steady rate,
    the grid's steady rate in the preset's own container, and the full-size whole-discharge flux
    over the grid's steady rate (1 where the preset's container keeps the full hopper's rate);
    means over the emptied runs, in g/s."""
    def rates(runs):
        done = runs[runs.emptied.astype(bool)].assign(
            whole=lambda d: 1e3 * d.mass_discharged / d.empty_time, steady=lambda d: 1e3 * d.steady_mass_rate)
        return done.groupby(["angle", "opening", "model"]).agg(
            runs=("seed", "size"), whole=("whole", "mean"), steady=("steady", "mean"))

    both = rates(full).join(rates(grid), lsuffix="_full", rsuffix="_grid", how="inner").reset_index()
    both["ratio"] = both.whole_full / both.steady_grid
    return both


def full_size_section(runs: pd.DataFrame, grid: pd.DataFrame | None = None) -> list[str]:
    """The thesis' quoted cases run at the thesis' own size (``full_size:``), beside the
    experiment's and the thesis DEM's empty times, unscaled; and, where the grid runs the same
    case in the preset's container, the two rates side by side (``box_against_full_size``)."""
    lines = ["## The quoted cases at full size\n",
             f"The thesis' own container (43 cm) and fill ({THESIS_PARTICLES} particles), so that the empty "
             "time needs no scaling; one run per model and seed. The steady rate is the 20–80 % steady "
             f"mass rate; the experiment's fill weighs {TOTAL_MASS_G:g} g, the thesis' spheres of the same "
             "count weigh more (docs/model.md#thesis-numbers).\n"]
    ref = {(float(q["angle_deg"]), float(q["opening"])): q for q in empty_time_reference()}
    rows = []
    for _, r in runs.sort_values(["angle", "opening", "model", "seed"]).iterrows():
        q = ref.get((float(r.angle), round(100 * float(r.opening), 6)))
        rows.append({"θ (deg)": r.angle, "D (cm)": 100 * r.opening, "model": r.model, "seed": r.seed,
                     "particles": r.particles, "status": r.status, "empty time (s)": r.empty_time,
                     "experiment (s)": q["experiment"] if q else np.nan,
                     "thesis DEM (s)": q.get(r.model, np.nan) if q else np.nan,
                     "jams": r.n_jams, "steady rate (g/s)": 1e3 * r.steady_mass_rate,
                     "wall time (s)": r.wall_time, "threads": r.threads,
                     "M particle-steps/s": r.particle_steps_per_second / 1e6})
    lines.append(_md(pd.DataFrame(rows)))
    both = box_against_full_size(runs, grid) if grid is not None else pd.DataFrame()
    if len(both):
        lines.append("The same cases in this preset's grid, in its own container: the full hopper's "
                     "whole-discharge flux (fill over empty time) over the grid's steady rate is 1 where the "
                     "container keeps the full hopper's rate (docs/findings.md#box).\n")
        lines.append(_md(pd.DataFrame({
            "θ (deg)": both.angle, "D (cm)": 100 * both.opening, "model": both.model,
            "full size: whole (g/s)": both.whole_full, "full size: steady (g/s)": both.steady_full,
            "grid: steady (g/s)": both.steady_grid, "grid runs": both.runs_grid,
            "full whole / grid steady": both.ratio})))
    return lines


def release_study_section(table: pd.DataFrame, config: dict) -> list[str]:
    """How much the empty time and the jam count depend on the release policy (release_study:)."""
    study = config["release_study"]
    run = campaign.release_runs(config)[0]
    scene = campaign.release_scene(config, run)
    c, p, j = scene["container"], scene["particles"], scene["jam"]
    lines = ["## How much the release of jams matters\n",
             f"The same cases and seeds under {len(study['releases'])} jam-release policies "
             f"(`release_study:`; `{_make(config, 'release_study')}`): {p['count']} particles in a "
             f"{100 * c['width']:g} cm container, {study['model']}. A tap gives every particle the same "
             "velocity pulse (a blow on the hopper; tap_angle 90: horizontal), a kick gives each particle "
             "the speed in a random direction; either grows by its growth factor after a release that freed "
             "nothing, and never adds more kinetic energy than its cap × M g d (the energy that lifts "
             f"the bed left by one mean diameter); {j['max_failed_kicks']} releases in a row that free "
             "nothing end a run as a permanent jam. The first policy is the reference: `Δ empty` is the "
             "change of the mean empty time against it on the same case, `Δ jams` that of the mean jam "
             "count. At small openings the empty time is the flow time plus the time the jams last, and "
             "the second part is the policy's.\n"]
    lines.append(_md(pd.DataFrame({
        "θ (deg)": table.angle, "D (cm)": 100 * table.opening, "release": table.release,
        "runs": table.runs, "emptied": table.emptied, "jammed": table.jammed,
        "empty time (s)": [f"{m:.3g} ± {e:.2g}" if np.isfinite(e) else (f"{m:.3g}" if np.isfinite(m) else "—")
                           for m, e in zip(table.empty_time, table.empty_time_sem)],
        "Δ empty": [f"{100 * x:+.0f} %" if np.isfinite(x) else "—" for x in table.empty_time_change],
        "jams": table.jams.round(1), "Δ jams": table.jams_change.round(1),
        "releases": table.releases.round(1), "most energy (M g d)": table.release_energy_max.round(3)})))
    other = table[table.release != table.release.iloc[0]]
    if len(other) and np.isfinite(other.empty_time_change).any():
        worst = other.loc[other.empty_time_change.abs().idxmax()]
        lines.append(f"The largest change of the mean empty time: {100 * worst.empty_time_change:+.0f} % "
                     f"(θ = {worst.angle:g}°, D = {100 * worst.opening:g} cm, {worst.release}); "
                     f"± is the standard error over the emptied seeds.\n")
    lines.append("![release study](figures/release_study.png)\n")
    return lines


def _ratio_text(points):
    """The box corrections used, per case, or nothing where the points table predates them."""
    if "flux_ratio" not in points:
        return ""
    per = points[points.fit == "all"].drop_duplicates(["angle", "opening"])
    if np.allclose(per.flux_ratio, per.flux_ratio.iloc[0]):
        return f": {per.flux_ratio.iloc[0]:.3g} at every case"
    return ": " + ", ".join(f"{r.flux_ratio:.3f} at {r.angle:g}° / {100 * r.opening:.1f} cm" for r in per.itertuples())


def fidelity_section(paths) -> list[str]:
    """The calibration's fidelity (snakemake calibrate; nothing when its tables are not made):
    the calibrated parameters, then experiment, thesis DEM, ours with the thesis' model and ours
    calibrated side by side, the residual of every data point and the hold-out check. ``paths``:
    the calibration's tables (and figure) that exist."""
    paths = _paths(paths)
    named = {Path(p).stem: p for p in paths if str(p).endswith(".csv")}
    if not {"calibration", "calibration_points", "calibration_fidelity"} <= set(named):
        return []
    from .analysis.calibration import SOURCES

    par, pts, fid = (pd.read_csv(named[k]) for k in ("calibration", "calibration_points", "calibration_fidelity"))
    lines = ["## Fidelity: calibrated against the experiment\n", _calibration_method(pts)]
    lines.extend(_calibrated_parameters(par, pts))
    lines.append(_fidelity_table(fid, SOURCES))
    lines.extend(_residuals(pts))
    lines.append("![calibration](figures/calibration.png)\n")
    return lines


def _calibration_method(pts) -> str:
    """How the calibration was fitted: a sequential design, or a surrogate over a design."""
    if "discrepancy" in pts:  # a sequential design (docs/calibration.md)
        return (
            "`snakemake -j2 calibrate` (docs/calibration.md): one parameter on a log scale, fitted at full "
            "size in rounds of fit, propose and run; per case, log flux against the parameter by maximum "
            "likelihood, runs that jammed for good or ran out of time entering as upper bounds (censored); "
            "residuals weighted by the run scatter and a model-discrepancy term of "
            f"{float(pts.discrepancy.iloc[0]):g} together. Fluxes are the experiment's definition: the fill "
            "over the empty time less the stops a tap ended at 4.5 cm, the flowing-time flux over a window of "
            "exits at 2.9 cm. The calibrated preset is `calibrated.yaml` beside this report.\n")
    return (
        "`snakemake -j2 calibrate` (docs/analyses.md#calibration): designed runs over the free parameters, "
        "a Gaussian-process surrogate of the steady flux at each case, the parameters minimising the "
        "residuals weighted by the seed-to-seed scatter, 95 % bootstrap intervals over seeds. Fluxes "
        "are the experiment's definition (its fill over the empty time), from the steady rate of the "
        "calibration's small container times its box correction (`calibration.flux_ratio`, the "
        "full-size flux over the small container's steady rate, measured by `hopper-sim flux-ratio`)"
        f"{_ratio_text(pts)}; empty times are {TOTAL_MASS_G:g} g over that flux. The calibrated preset "
        "is `calibrated.yaml` beside this report.\n")


def _calibrated_parameters(par, pts) -> list[str]:
    """The parameters with their intervals, those at the edge of their range, and the fits that
    no value brings within the scatter."""
    lines = [_md(pd.DataFrame({
        "fit": par.fit, "parameter": par.parameter,
        "estimate [95 %]": [_ci(v, a, b, "{:.3g}") for v, a, b in zip(par.estimate, par.lo, par.hi)],
        "range": [f"{a:g}–{b:g}" for a, b in zip(par.low_bound, par.high_bound)],
        "χ²": par.chi2.round(2), "fitted cases": par.fitted_cases,
        "χ²/dof": (par.chi2 / par.dof).round(2) if "dof" in par else np.nan}))]
    edge = par[np.isclose(par.estimate, par.low_bound) | np.isclose(par.estimate, par.high_bound)]
    if len(edge):
        lines.append("At the edge of its range (widen it in `calibration.parameters`): "
                     + ", ".join(f"{r.parameter} ({r.fit})" for r in edge.itertuples()) + ".\n")
    bad = par[(par.chi2 / par.get("dof", 1)) > 4].drop_duplicates("fit")
    fitted_pts = pts[pts.fitted.astype(bool) & pts.target.notna()]
    for r in bad.itertuples():
        worst = fitted_pts[fitted_pts.fit == r.fit].sort_values("z", key=abs).iloc[-1]
        lines.append(f"Fit '{r.fit}': χ²/dof = {r.chi2 / getattr(r, 'dof', 1):.1f}: no value in the ranges "
                     f"brings the model within the {'weights' if 'discrepancy' in pts else 'seed scatter'} of "
                     f"the experiment (the intervals are widened "
                     f"by the Birge ratio √(χ²/dof)); the point that resists most is θ = {worst.angle:g}°, "
                     f"D = {100 * worst.opening:g} cm (z = {worst.z:.1f}, the model "
                     f"{'too slow' if worst.residual > 0 else 'too fast'}).\n")
    return lines


def _fidelity_table(fid, sources) -> str:
    """Experiment, thesis DEM, ours with the thesis' model and ours calibrated, per number."""
    def label(r):
        if r.quantity == "kd":
            return "kd (cm)"
        if r.quantity == "slope":
            return f"slope {r.angle:g}°"
        what = "empty time (s)" if r.quantity == "empty_time" else "flux (g/s)"
        return f"{what} {r.angle:g}° / {100 * r.opening:g} cm"

    fid = fid.assign(number=[label(r) for r in fid.itertuples()],
                     text=[_ci(v, a, b) for v, a, b in zip(fid.value, fid.lo, fid.hi)])
    rank = fid.quantity.map({"kd": 0, "slope": 1, "empty_time": 2, "flux": 3})
    order = list(dict.fromkeys(fid.assign(rank=rank).sort_values(["rank", "angle", "opening"]).number))
    table = fid.pivot_table(index="number", columns="source", values="text", aggfunc="first").reindex(order)
    table = table[[s for s in sources if s in table.columns]].rename(columns=sources).fillna("—")
    return _md(table.reset_index().rename(columns={"number": ""}))


def _residuals(pts) -> list[str]:
    """The residual of every data point, and how well the hold-out fit predicts the rest."""
    weight = ("the run scatter and the discrepancy term together, in log flux" if "discrepancy" in pts
              else "one run's seed scatter")
    lines = [f"Residual of every data point (experiment − calibrated prediction; z: over {weight}; "
             "fitted: used by that fit, else predicted):\n"]
    lines.append(_md(pd.DataFrame({
        "fit": pts.fit, "θ (deg)": pts.angle, "D (cm)": 100 * pts.opening, "fitted": pts.fitted,
        "experiment (g/s)": pts.target.round(2), "prediction [95 %]": [_ci(v, a, b) for v, a, b in
                                                                        zip(pts.prediction, pts.lo, pts.hi)],
        "residual": pts.residual.round(2), "z": pts.z.round(2)})))
    ho = pts[(pts.fit == "holdout") & ~pts.fitted.astype(bool) & pts.target.notna()]
    if len(ho):
        lines.append(f"Hold-out: calibrated on the {', '.join(f'{a:g}°' for a in sorted(pts[(pts.fit == 'holdout') & pts.fitted.astype(bool)].angle.unique()))} "
                     f"line alone, the model predicts the other cases with |z| up to {ho.z.abs().max():.1f} "
                     f"(rms {np.sqrt(np.mean(ho.z ** 2)):.1f}).\n")
    return lines


def _paths(value):
    """A path, a list of paths or nothing, as a list."""
    if not value:
        return []
    return [value] if isinstance(value, (str, Path)) else list(value)


def _optional(value):
    """The path of an input that only some presets have (given as a path or a list), or None."""
    paths = _paths(value)
    return paths[0] if paths else None


# Inputs of write_report that only some presets have: a path, or None or an empty list.
OPTIONAL_INPUTS = ("laws", "avalanche_tail", "jam_probability", "jamming_tau", "jamming_laws",
                   "release_study", "calibration", "movie", "thesis_cost", "full_size", "release_runs",
                   "arches", "arch_releases", "jamming_arches", "jamming_arch_walk", "model_study")


@dataclass
class ReportInputs:
    """What the report's sections read: the config, the tables every preset has, the optional
    inputs by name, and the two things several sections share (the grid's scene, the
    full-size runs)."""
    config: dict
    runs: pd.DataFrame
    beverloo: pd.DataFrame
    tau: pd.DataFrame
    law: pd.DataFrame
    inputs: dict
    scene: dict = field(init=False)
    full: pd.DataFrame | None = field(init=False)

    def __post_init__(self):
        self.scene = campaign.scene_for(self.config, **campaign.runs(self.config)[0])
        self.full = self.table("full_size")

    @property
    def preset(self) -> dict:
        return self.config.get("preset", {})

    def path(self, name):
        """The path of optional input ``name``, or None where the preset has no such part."""
        if name not in OPTIONAL_INPUTS:
            raise KeyError(f"{name} is not one of the report's optional inputs")
        return _optional(self.inputs.get(name))

    def table(self, name) -> pd.DataFrame | None:
        path = self.path(name)
        return pd.read_csv(path) if path else None


def _header(r: ReportInputs) -> list[str]:
    """Title, the preset's description and the scene the grid runs."""
    lines = [f"# hopper_sim campaign report: {r.preset.get('name', 'preset')}\n",
             r.preset.get("description", "").strip() + "\n"]
    if r.preset.get("quick", False):
        lines.append(
            "> **This is the quick preset**: a scaled-down hopper with the thesis' particles and contact "
            "laws. The full study is `snakemake -j2 --configfile config/thesis.yaml` (docs/workflow.md#presets).\n")
    scene = r.scene
    c, p = scene["container"], scene["particles"]
    lines.append(f"Scene: container {100 * c['width']:g} cm wide, {p['count']} particles "
                 f"(d = {', '.join(f'{100 * d:g}' for d in p['diameters'])} cm, number fractions "
                 f"{', '.join(map(str, p['fractions']))}), E = {scene['material']['youngs']:g} Pa, "
                 f"ν = {scene['material']['poisson']}, μ = {scene['friction']['particle']} (particle), "
                 f"{scene['friction']['wall']} (wall); β or F_y from e = {scene['material']['restitution']['target']} "
                 f"at {scene['material']['restitution']['at_speed']} m/s. {len(r.runs)} runs.\n")
    return lines


def _quoted_empty_times(r: ReportInputs) -> pd.DataFrame:
    """The thesis' quoted cases: experiment, thesis DEM and ours (scaled to 8750 particles, and
    at full size where the preset ran them)."""
    def at_case(table, q):
        return table[np.isclose(table.angle, q["angle_deg"]) & np.isclose(100 * table.opening, q["opening"])]

    rows = []
    for q in empty_time_reference():
        g = at_case(r.runs, q)
        for model in ("plastic", "elastic"):
            ours = g[g.model == model]
            val = (ours.empty_time * THESIS_PARTICLES / ours.particles).mean() if len(ours) else np.nan
            row = {"θ (deg)": q["angle_deg"], "D (cm)": q["opening"], "model": model,
                   "experiment (s)": q["experiment"], "thesis DEM (s)": q[model],
                   "ours, scaled to 8750 (s)": f"{val:.2f}" if np.isfinite(val) else "not in this preset"}
            if r.full is not None:
                big = at_case(r.full, q)
                big = big[(big.model == model) & big.emptied.astype(bool)]
                row["ours at full size (s)"] = f"{big.empty_time.mean():.2f}" if len(big) else "not run"
            rows.append(row)
    return pd.DataFrame(rows)


def _empty_times(r: ReportInputs) -> list[str]:
    """Empty time and jams per case, then the quoted cases beside the thesis' numbers."""
    lines = ["## Empty time and jams\n",
             "Empty times are for this preset's fill; the figure scales them by 8750/N to the thesis' fill.\n"]
    summ = r.runs.groupby(["model", "angle", "opening"]).agg(
        runs=("seed", "size"), emptied=("emptied", "sum"), empty_time=("empty_time", "mean"),
        jams=("n_jams", "mean"), steady_rate_g_s=("steady_mass_rate", lambda s: 1e3 * s.mean()),
        thesis_flux_g_s=("thesis_flux", "mean")).reset_index()
    summ["opening"] = 100 * summ["opening"]
    lines.append(_md(summ.rename(columns={"opening": "D (cm)", "angle": "θ (deg)", "empty_time": "empty time (s)"})))
    lines.append("Quoted empty times (docs/model.md#thesis-numbers) beside ours. Scaling a smaller fill's empty time by 8750/N "
                 "overstates it somewhat (the final emptying of the funnel weighs more in a small fill)"
                 + ("; the full-size study's runs need no scaling (section below).\n" if r.full is not None
                    else "; `config/thesis.yaml` runs these cases at full size.\n"))
    lines.append(_md(_quoted_empty_times(r)))
    if r.full is not None:
        lines.extend(full_size_section(r.full, r.runs))
    lines.append("![empty time](figures/empty_time.png)\n")
    return lines


def _beverloo(r: ReportInputs) -> list[str]:
    """The Beverloo fits, ours and the published ones, with their intervals."""
    lines = ["## Beverloo fits\n",
             "One kd shared by all angles, one slope per angle, 95 % intervals. `thesis_flux` is the "
             f"thesis' definition (its {TOTAL_MASS_G:g} g over the empty time, per particle discharged), fitted "
             "against D in cm so that kd and the slopes sit beside the published numbers; `area_rate` is "
             "the measured steady 2D volumetric rate V (m²/s) against D (m), with C = s^(3/2)/g^(1/2).\n"]
    rows = []
    for _, f in r.beverloo.iterrows():
        rows.append({"source": f.source, "model": f.model if isinstance(f.model, str) else "",
                     "quantity": f.quantity, "θ (deg)": f.angle,
                     "kd": _ci(f.kd, f.get("kd_lo", np.nan), f.get("kd_hi", np.nan)),
                     "slope": _ci(f.slope, f.get("slope_lo", np.nan), f.get("slope_hi", np.nan)),
                     "C": _ci(f.get("C", np.nan), f.get("C_lo", np.nan), f.get("C_hi", np.nan)),
                     "note": f.note if isinstance(f.note, str) else ""})
    lines.append(_md(pd.DataFrame(rows)))
    lines.append("![Beverloo](figures/beverloo.png)\n")
    return lines


def _survival(r: ReportInputs) -> list[str]:
    """τ of the survival studies beside the thesis', then τ per grid case and its eq. 4.5 law."""
    tau = r.tau
    lines = ["## Jamming: survival of flow intervals\n"]
    st = tau[tau.study.notna() & (tau.study != "")]
    lines.append(_md(pd.DataFrame({
        "study": st.study, "runs": st.runs, "jams": st.jams, "flow time (s)": st.flow_time,
        "τ (s) [95 %]": [_ci(a, b, c) for a, b, c in zip(st.tau, st.tau_lo, st.tau_hi)]})))
    study = thesis_values()["survival"]["study"]
    lines.append(f"The thesis: {study['runs']} plastic runs at {study['angle_deg']}°, D = {study['opening']} cm "
                 f"gave {study['jams_total']} jams; τ was obtainable for 15° and 30° only, and all its τ were "
                 "below the experiment's.\n")
    lines.append("![survival](figures/survival.png)\n")
    grid = tau[tau.study.isna() | (tau.study == "")]
    lines.append("τ per case over all runs (exact χ² intervals; ∞: no jam) and the eq. 4.5 law "
                 "τ = A (d/g)^½ [(D − kd)/d]^α:\n")
    lines.append(_md(pd.DataFrame({
        "model": grid.model, "θ (deg)": grid.angle, "D (cm)": 100 * grid.opening, "jams": grid.jams,
        "τ (s) [95 %]": [_ci(a, b, c) for a, b, c in zip(grid.tau, grid.tau_lo, grid.tau_hi)]})))
    lines.append(_md(r.law))
    lines.append("![tau](figures/tau.png)\n")
    return lines


def _flow_laws(r: ReportInputs) -> list[str]:
    laws = r.table("laws")
    return flow_law_section(laws, r.tau) if laws is not None else []


def _avalanches(r: ReportInputs) -> list[str]:
    tail = r.table("avalanche_tail")
    return avalanche_section(tail) if tail is not None else []


def _jam_probability(r: ReportInputs) -> list[str]:
    table = r.table("jam_probability")
    return jam_probability_section(table, r.config) if table is not None else []


def _jamming_laws(r: ReportInputs) -> list[str]:
    if not (r.path("jamming_tau") and r.path("jamming_laws")):
        return []
    return jamming_law_section(r.table("jamming_laws"), r.table("jamming_tau"))


def _release_study(r: ReportInputs) -> list[str]:
    table = r.table("release_study")
    return release_study_section(table, r.config) if table is not None else []


def _arches(r: ReportInputs) -> list[str]:
    if not (r.path("arches") and r.path("arch_releases")):
        return []
    from .report_arches import arch_section

    return arch_section(r.path("arches"), r.path("arch_releases"), r.path("jamming_arches"),
                        r.path("jamming_arch_walk"))


def _model_study(r: ReportInputs) -> list[str]:
    if not (r.path("model_study") and "model_study" in r.config):
        return []
    from .report_model_study import model_study_section

    return model_study_section(r.path("model_study"), r.config)


def _fidelity(r: ReportInputs) -> list[str]:
    return fidelity_section(r.inputs.get("calibration"))


def _pictures(r: ReportInputs) -> list[str]:
    """The snapshot run's figures, and its movie where the workflow made one."""
    lines = ["## Pictures\n",
             "![snapshot](figures/snapshot.png) ![force chains](figures/force_chains.png) "
             "![velocity field](figures/velocity_field.png)\n"]
    movie = r.path("movie")
    if movie:
        lines.append(f"[Movie of the snapshot run](figures/{Path(movie).name}) (MP4, real time, particles "
                     f"coloured by speed; `hopper-sim movie RUN.nc --out run.mp4` makes one of any run "
                     f"with frames).\n")
    return lines


def _deep_overlaps(r: ReportInputs) -> list[str]:
    return deep_overlap_section(r.runs, r.scene)


def _thesis_cost_text(r: ReportInputs) -> str:
    """What the full thesis preset costs at the throughput measured here: the expected
    core-hours where the runs give a measured fraction of the scheduled steps, else the bound."""
    per_core, basis = cost_basis(r.runs, r.full)
    fraction = scheduled_fraction(r.runs, r.full, r.table("release_runs"))
    est = full_study_cost(r.table("thesis_cost"), per_core, fraction)
    text = (f"**The full thesis preset** (`config/thesis.yaml`: {est['grid_runs']} grid runs of "
            f"{THESIS_PARTICLES} particles, {est['runs']} runs with its jamming and release studies) ")
    if "expected_core_hours" not in est:
        return text + (f"is bounded by about {est['particle_steps']:.3g} particle-steps, "
                       f"**{est['core_hours']:.0f} core-hours** at the throughput measured on {basis}: the "
                       "scheduling estimate from the thesis' Beverloo line, doubled for jams (see "
                       "`hopper_sim.campaign`).\n")
    return text + (f"is expected to cost about {est['expected_particle_steps']:.3g} particle-steps, "
                   f"**{est['expected_core_hours']:.0f} core-hours** at the throughput measured on {basis}. "
                   "Each run's steps come from the scheduling estimate (the thesis' Beverloo line, every "
                   "particle for twice the discharge: the job's time limit, "
                   f"{est['particle_steps']:.3g} particle-steps or {est['core_hours']:.0f} core-hours in all), "
                   "times the fraction of it that this preset's runs took at the nearest angle: "
                   + ", ".join(f"{f.fraction:.2f} at {f.angle:g}° ({f.runs} runs, one run at most "
                               f"{f.largest:.2f})" for f in fraction.itertuples()) + ".\n")


def _run_costs(r: ReportInputs) -> list[str]:
    """Each run's cost, their throughput, the full study's cost and where the checks are."""
    runs = r.runs
    lines = ["## Run costs\n"]
    cost = runs[["model", "angle", "opening", "seed", "particles", "dt", "steps", "threads", "wall_time",
                 "particle_steps_per_second", "max_overlap_ratio"]].copy()
    cost["opening"] = 100 * cost["opening"]
    lines.append(_md(cost))
    lines.append(f"Total wall time of the runs: {runs.wall_time.sum() / 60:.1f} min (job time, summed); "
                 f"median throughput {per_core_throughput(runs) / 1e6:.2f} million particle-steps per second per core.\n")
    if r.path("thesis_cost"):
        lines.append(_thesis_cost_text(r))
    lines.append("The numerical checks (error against run time for each integrator and time step, and the "
                 f"stability matrix) are a target of their own: `{_make(r.config, 'verify')}` writes them to "
                 f"`{campaign.results_root(r.config)}/verification.md`.\n")
    return lines


def _left_out(r: ReportInputs) -> list[str]:
    return ["## What this preset leaves out\n",
            r.preset.get("leaves_out", "Nothing: this is the full study.").strip() + "\n"]


# The report's sections in order; each gives its lines, none where the preset has no such part.
SECTIONS = (_header, _empty_times, _beverloo, _survival, _flow_laws, _avalanches, _jam_probability,
            _jamming_laws, _release_study, _model_study, _arches, _fidelity, _pictures, _deep_overlaps, _run_costs,
            _left_out)


def write_report(out, config: dict, *, runs, beverloo, tau, law, **inputs):
    """report.md from the preset's tables (paths); the optional ones (``OPTIONAL_INPUTS``) are
    None or an empty list when the preset has no such part. Further inputs (the figures, the
    intervals) are accepted only so that the report is remade when they change."""
    report = ReportInputs(config, pd.read_csv(runs), pd.read_csv(beverloo), pd.read_csv(tau),
                          pd.read_csv(law), inputs)
    Path(out).write_text("\n".join(line for section in SECTIONS for line in section(report)))


def write_verification(collisions: pd.DataFrame, discharge: pd.DataFrame, stability: pd.DataFrame, out,
                       plates: pd.DataFrame | None = None):
    """results/<preset>/verification.md: the work-precision tables, the chosen safety, the
    plates case at dt and dt/2 (``verification.plate_dt_summary``), the stability matrix."""
    from .engine.timestep import DEFAULT_SAFETY
    from .verification import choose_safety

    chosen = choose_safety(collisions, discharge)
    lines = ["# Verification: error against run time, and stability\n",
             "Produced by `snakemake -j2 verify`. Velocity Verlet (the default), the same with "
             "velocity-dependent forces from a predicted full-step velocity (`verlet_predicted`), and "
             "explicit Euler (first order, not symplectic), at time steps dt = safety × min(Hertz "
             "contact time, Rayleigh time).\n",
             "## Binary collision against closed forms\n",
             "Worst relative error over the impact speeds; Hertz: undamped (restitution 1, contact time, "
             "maximum overlap); Thornton & Ning at V_i/V_y = 20 (restitution against the closed form, "
             "maximum overlap from the energy balance; its contact time has no closed form).\n"]
    stable = collisions[collisions.stable.astype(bool)]
    tab = stable.groupby(["integrator", "law", "safety"]).agg(
        dt=("dt", "first"), restitution=("err_restitution", "max"), contact_time=("err_contact_time", "max"),
        max_overlap=("err_max_overlap", "max"), wall_time=("wall_time", "sum")).reset_index()
    lines.append(_md(tab, floatfmt=".3g"))
    lines.append("## Steady discharge rate of a small hopper\n")
    lines.append("400 thesis particles, 12 cm wide, θ = 60°, D = 3.5 cm; error of the seed-averaged steady "
                 "area rate against velocity Verlet at the reference safety, beside the seed-to-seed "
                 "standard error of that average.\n")
    lines.append(_md(discharge, floatfmt=".3g"))
    lines.append("Each time step gives an independent chaotic realisation of the same seeds, so this "
                 "time-step error carries statistical noise of about √2 times the standard error: below "
                 "that level it is not resolved, and a single point above it can be noise.\n")
    lines.append("![work-precision](verify/work_precision.png)\n")
    lines.append("## The default time step\n")
    if chosen is None:
        lines.append("No safety fraction met both criteria.\n")
    else:
        col = stable[(stable.integrator == "verlet") & np.isclose(stable.safety, chosen)]
        dis = discharge[(discharge.integrator == "verlet") & np.isclose(discharge.safety, chosen)].iloc[0]
        worst = np.nanmax(col[["err_restitution", "err_contact_time", "err_max_overlap"]].to_numpy())
        lines.append(
            f"The cheapest safety whose collision errors stay below 1 % and whose discharge-rate "
            f"time-step error stays below the statistical error: **{chosen:g}** (worst collision error "
            f"{100 * worst:.2f} %; discharge-rate error {100 * dis.dt_error:.2f} % against a standard "
            f"error of {100 * dis.stat_error:.2f} %). The code's default is {DEFAULT_SAFETY:g}"
            + (" — the same." if np.isclose(chosen, DEFAULT_SAFETY) else " — **they differ**.") + "\n")
    if plates is not None:
        lines.append("## Disks between plates: does the time step decide the jams?\n")
        lines.append("Disks with static face friction on the plates (docs/model/plate-friction.md) in a "
                     "hopper that jams (`verification.PLATE_SCENE`), at the disks' default dt and at dt/2 "
                     "over the same seeds: the steady area rate, the jams, and the total time the flow stood "
                     "still (each jam to the tap that released it, a last one to the run's end), each seed-"
                     "averaged with its standard error; z: the difference from the default dt over the two "
                     "means' combined standard error (|z| < 2: no difference the seeds resolve). permanent: runs "
                     "ended by a jam no tap released.\n")
        lines.append(_md(plates, floatfmt=".3g"))
    lines.append("## Stability matrix\n")
    lines.append("Each case with the automatic time step: `ok` ran to its end (energy drift: change of kinetic "
                 "+ gravitational energy over the potential energy the bed can release; negative is "
                 "dissipation), `stopped` ended early with the error shown, `refused` was rejected before "
                 "running.\n")
    cols = ["case", "outcome", "dt", "energy_drift", "max_overlap", "wall_time", "detail"]
    lines.append(_md(stability[cols], floatfmt=".3g"))
    Path(out).write_text("\n".join(lines))
