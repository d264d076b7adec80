"""The arch census of run files (``scene.arches`` finds and records the arches): one entry per
jam, the releases that met it, tables for the campaign, and To, Lai & Pak's restricted random
walk as a prediction of J(D/d) from arch statistics.

- ``census(ds)``: per jam of a run file (``io.run_checks.check_arches`` first), its arch at the
  jam (members left to right, their centres and radii, span, Lozano et al.'s angles, load) and
  each release it met: whether it broke the arch (``arch_broken``) and the energy it added;
- ``arch_rows`` / ``release_rows``: the same as table rows (one per jam, one per release);
- ``walk_probability`` / ``predicted_jam_probability``: the restricted random walk.

The restricted random walk (after To, Lai & Pak, PRL 86, 71 (2001); To & Lai, PRE 66, 011308
(2002)). An arch of n disks of diameter d is the path of a walker that starts at the centre of
the left foot and makes n - 1 steps of length d (touching neighbours), each at an angle to the
horizontal drawn independently from a step-angle distribution: uniform on (-90°, 90°) as To et
al. assume, or the inclinations of consecutive members' centres measured in this project's
arches ("from arch statistics"). The walk is restricted to arches that can stand: each
member's angle with its neighbours at most 180° (the step angles never increase, a convex arch
with no Lozano defect), and it closes at the first step whose horizontal reach X exceeds
D/d - 1 (the end disk then rests on the right lip, X <= D/d as a step is at most d); it must
close within ``max_members``. ``walk_probability`` is the chance that such a walk closes: the
chance that one attempt at an arch, disks arriving at random, blocks the outlet. A discharge
makes many attempts; J = 1 - (1 - p)^m with m attempts fitted to the measured J
(``predicted_jam_probability``): one parameter, the shape in D/d is the model's.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..scene.arches import members_of


def census(ds) -> list[dict]:
    """One dict per jam of a run file with the arch census: jam, time (s, when the jam was seen),
    jam_time (its last exit), members (left to right), x, y, radius (m), size, span (m),
    span_over_D, bond_angles and max_bond_angle (degrees), load (N), and releases: one dict per
    release that met this jam (kick, time, broke: True / False / None unknown, energy J,
    energy_fraction, speed m/s, released: flow resumed; arch_size and max_bond_angle of the
    arch it met). No jam: an empty list."""
    sizes = np.asarray(ds.arch_size.values, np.int64)
    groups = [members_of(sizes, np.asarray(ds[k].values)) for k in
              ("arch_member", "arch_x", "arch_y", "arch_radius", "arch_bond_angle")]
    jam_of = np.asarray(ds.arch_jam.values, np.int64)
    kick_of = np.asarray(ds.arch_kick.values, np.int64)
    n_jams = int(ds.sizes.get("jam", 0))
    opening = float(ds.attrs["opening_m"])
    broke = np.asarray(ds.arch_broken.values, np.int64)
    out = []
    for jam in range(n_jams):
        rows = np.flatnonzero(jam_of == jam)
        if rows.size == 0:
            continue
        c = int(rows[0])
        m, x, y, r, ang = (g[c] for g in groups)
        span = float(ds.arch_span.values[c])
        releases = []
        for d in rows:
            k = int(kick_of[d])
            if k < 0 or k >= ds.sizes.get("kick", 0):
                continue
            releases.append({"kick": k, "time": float(ds.kick_time.values[k]),
                             "broke": None if broke[d] < 0 else bool(broke[d]),
                             "energy": float(ds.kick_energy.values[k]),
                             "energy_fraction": float(ds.kick_energy_fraction.values[k]),
                             "speed": float(ds.kick_speed.values[k]),
                             "released": bool(ds.kick_released.values[k]),
                             "arch_size": int(sizes[d]),
                             "max_bond_angle": _num(ds.arch_max_bond_angle.values[d])})
        out.append({"jam": jam, "time": float(ds.arch_time.values[c]),
                    "jam_time": float(ds.jam_time.values[jam]), "size": int(m.size),
                    "members": [int(v) for v in m], "x": [float(v) for v in x], "y": [float(v) for v in y],
                    "radius": [float(v) for v in r], "span": _num(span),
                    "span_over_D": _num(span / opening), "bond_angles": [float(v) for v in ang],
                    "max_bond_angle": _num(ds.arch_max_bond_angle.values[c]),
                    "load": _num(ds.arch_load.values[c]), "releases": releases})
    return out


def _num(v):
    """A float, or None for NaN (JSON has no NaN)."""
    v = float(v)
    return v if math.isfinite(v) else None


def _case(ds):
    return {"model": ds.attrs["model"], "angle": float(ds.attrs["angle_deg"]),
            "opening": float(ds.attrs["opening_m"]), "seed": int(ds.attrs["seed"]),
            "d_mean": float(2 * np.mean(ds.radius.values))}


def arch_rows(ds, run="") -> list[dict]:
    """One row per jam: the case, the arch's size, span/D, largest angle, load, its releases
    (how many, whether the first broke it) and the energy added until one broke it."""
    case = _case(ds)
    rows = []
    for a in census(ds):
        rel = a["releases"]
        until = next((k for k, r in enumerate(rel) if r["broke"]), None)
        rows.append({**case, "run": run, "jam": a["jam"], "size": a["size"], "span": a["span"],
                     "span_over_D": a["span_over_D"], "max_bond_angle": a["max_bond_angle"],
                     "load": a["load"], "releases": len(rel),
                     "first_broke": np.nan if not rel or rel[0]["broke"] is None else float(rel[0]["broke"]),
                     "energy_to_break": sum(r["energy"] for r in rel[:until + 1]) if until is not None else np.nan,
                     "released": any(r["released"] for r in rel),
                     "inclinations": " ".join(f"{v:.2f}" for v in inclinations(a["x"], a["y"]))})
    return rows


def release_rows(ds, run="") -> list[dict]:
    """One row per release that met an arch: the arch's size and largest angle, whether the
    release broke it, the energy it added."""
    case = _case(ds)
    return [{**case, "run": run, "jam": a["jam"], **{k: r[k] for k in
             ("kick", "time", "energy", "energy_fraction", "speed", "released", "arch_size", "max_bond_angle")},
             "broke": np.nan if r["broke"] is None else float(r["broke"])}
            for a in census(ds) for r in a["releases"]]


def inclinations(x, y) -> np.ndarray:
    """Degrees from the horizontal of the lines joining consecutive members' centres."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    return np.degrees(np.arctan2(np.diff(y), np.diff(x)))


def walk_probability(d_over_d, step_angles=None, walks=20000, max_members=40, seed=0) -> np.ndarray:
    """The chance that a restricted random walk closes an arch over an outlet of D/d (module
    docstring), per value of ``d_over_d``; ``step_angles`` (degrees) the measured inclinations
    to draw steps from, None: uniform on (-90°, 90°). Monte Carlo with ``walks`` walks."""
    rng = np.random.default_rng(seed)
    steps = max_members - 1
    if step_angles is None or len(step_angles) == 0:
        theta = rng.uniform(-math.pi / 2, math.pi / 2, (walks, steps))
    else:
        pool = np.radians(np.asarray(step_angles, float))
        theta = rng.choice(pool, (walks, steps))
    reach = np.cumsum(np.cos(theta), axis=1)       # horizontal reach after each step, in d
    convex = np.cumprod(np.concatenate([np.ones((walks, 1), bool), np.diff(theta, axis=1) <= 0], 1), 1)
    out = []
    for r in np.atleast_1d(np.asarray(d_over_d, float)):
        need = r - 1.0
        if need <= 0:
            out.append(1.0)  # one disk rests on both lips
            continue
        closes = reach > need
        first = np.where(closes.any(1), closes.argmax(1), -1)
        ok = (first >= 0) & convex[np.arange(walks), np.maximum(first, 0)].astype(bool)
        out.append(float(ok.mean()))
    return np.asarray(out)


def predicted_jam_probability(d_over_d, measured, p) -> tuple[np.ndarray, float]:
    """J = 1 - (1 - p)^m at each D/d for per-attempt probabilities ``p``, with the attempts m
    fitted to the ``measured`` J (least squares over the finite points); returns (J, m)."""
    from scipy.optimize import minimize_scalar

    p = np.clip(np.asarray(p, float), 0.0, 1.0)
    j = np.asarray(measured, float)
    ok = np.isfinite(j)
    if not ok.any() or not (p[ok] > 0).any():
        return np.full(p.shape, np.nan), math.nan

    def loss(log_m):
        return float(np.sum((1 - (1 - p[ok]) ** math.exp(log_m) - j[ok]) ** 2))

    res = minimize_scalar(loss, bounds=(-5, 15), method="bounded")
    m = math.exp(res.x)
    return 1 - (1 - p) ** m, m


def arch_tables(paths) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(arches, releases) of the run files ``paths``, each checked (RunFileError otherwise)."""
    from ..io.run_checks import check_arches, check_run, open_run

    arches, releases = [], []
    for p in paths:
        ds = open_run(p)
        check_run(ds, p)
        check_arches(ds, p)
        arches.extend(arch_rows(ds, str(p)))
        releases.extend(release_rows(ds, str(p)))
    cols = ["model", "angle", "opening", "seed", "d_mean", "run", "jam", "size", "span", "span_over_D",
            "max_bond_angle", "load", "releases", "first_broke", "energy_to_break", "released", "inclinations"]
    rcols = ["model", "angle", "opening", "seed", "d_mean", "run", "jam", "kick", "time", "energy",
             "energy_fraction", "speed", "released", "arch_size", "max_bond_angle", "broke"]
    return pd.DataFrame(arches, columns=cols), pd.DataFrame(releases, columns=rcols)


def arch_summary(arches: pd.DataFrame) -> pd.DataFrame:
    """Per model, angle and opening: jams with an arch, mean size and span/D, largest angle."""
    found = arches[arches["size"] > 0]
    if found.empty:
        return pd.DataFrame(columns=["model", "angle", "opening", "jams", "size", "span_over_D",
                                     "max_bond_angle", "defects"])
    g = found.groupby(["model", "angle", "opening"])
    return g.agg(jams=("size", "size"), size=("size", "mean"), span_over_D=("span_over_D", "mean"),
                 max_bond_angle=("max_bond_angle", "mean"),
                 defects=("max_bond_angle", lambda s: float((s > 180).mean()))).reset_index()


def rrw_table(jam_probability: pd.DataFrame, arches: pd.DataFrame, walks=20000) -> pd.DataFrame:
    """Measured J(D/d) beside the restricted random walk's, with uniform and measured step angles,
    per model and angle of the jam-probability table."""
    rows = []
    for (model, angle), g in jam_probability.groupby(["model", "angle"]):
        g = g.sort_values("D_over_d")
        mine = arches[(arches.model == model) & (arches.angle == angle) & (arches["size"] > 1)]
        measured = np.concatenate([np.asarray(s.split(), float) for s in mine.inclinations if isinstance(s, str)]
                                  ) if len(mine) else np.zeros(0)
        out = {"model": model, "angle": angle, "D_over_d": g.D_over_d.values, "J": g.J.values}
        for name, angles in (("uniform", None), ("measured", measured if measured.size else None)):
            p = walk_probability(g.D_over_d.values, angles, walks=walks)
            pred, m = predicted_jam_probability(g.D_over_d.values, g.J.values, p)
            out[f"p_{name}"], out[f"J_{name}"], out[f"attempts_{name}"] = p, pred, np.full(len(g), m)
        out["step_angles"] = np.full(len(g), measured.size)
        rows.append(pd.DataFrame(out))
    cols = ["model", "angle", "D_over_d", "J", "p_uniform", "J_uniform", "attempts_uniform",
            "p_measured", "J_measured", "attempts_measured", "step_angles"]
    return pd.concat(rows, ignore_index=True)[cols] if rows else pd.DataFrame(columns=cols)
