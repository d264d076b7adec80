"""How much the empty time and the jam count depend on how jams are released.

The preset's ``release_study:`` runs the same cases and seeds under several release policies
(kick or tap, and their strengths); at small openings the empty time is the flow time plus the
time the jams last, and the second part is the release policy's doing. This module turns the
study's runs table into one row per case and policy, with the change against the reference
policy (the preset's own, the first listed).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats


def release_label(scene) -> str:
    """A short name for a scene's release policy: 'tap 90 deg 0.05 m/s, cap 0.5 MgD'."""
    j = scene["jam"]
    if j["release"] == "none":
        return "none (run ends at its first jam)"
    if j["release"] == "tap":
        what = f"tap {j['tap_angle']:g} deg {j['tap_speed']:g} m/s"
    else:
        what = f"kick {j['kick_speed']:g} m/s"
    return f"{what}, cap {j['max_energy']:g} MgD"


def _summary(g: pd.DataFrame) -> dict:
    empty = g.loc[g.emptied, "empty_time"].to_numpy(float)
    n = empty.size
    sem = float(stats.sem(empty)) if n > 1 else np.nan
    return {
        "runs": len(g), "emptied": n, "jammed": int((g.status == "jammed").sum()),
        "empty_time": float(empty.mean()) if n else np.nan, "empty_time_sem": sem,
        "jams": float(g.n_jams.mean()), "releases": float(g.n_kicks.mean()),
        "release_energy_max": float(g.release_energy_max.max()),
    }


def release_table(runs: pd.DataFrame, order) -> pd.DataFrame:
    """One row per (angle, opening, model, release): runs, how many emptied and jammed, mean
    empty time of the emptied ones with its standard error, mean jams and releases per run, the
    largest energy any release added (in M g d), and the mean empty time and jam count against
    those of ``order[0]``, the reference policy, on the same case."""
    rows = []
    for (a, d, m, r), g in runs.groupby(["angle", "opening", "model", "release"], sort=False):
        rows.append(dict(angle=a, opening=d, model=m, release=r, **_summary(g)))
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    out["order"] = out.release.map({name: k for k, name in enumerate(order)})
    out = out.sort_values(["angle", "opening", "model", "order"]).drop(columns="order")
    ref = out[out.release == order[0]].set_index(["angle", "opening", "model"])
    key = pd.MultiIndex.from_frame(out[["angle", "opening", "model"]])
    out["empty_time_change"] = out.empty_time.to_numpy() / ref.empty_time.reindex(key).to_numpy() - 1
    out["jams_change"] = out.jams.to_numpy() - ref.jams.reindex(key).to_numpy()
    return out.reset_index(drop=True)
