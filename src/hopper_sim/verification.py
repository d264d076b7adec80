"""Work-precision study and stability matrix (the numerical analyst's checks).

Work-precision: for each integrator and time-step safety fraction, the error of
- the binary collision against closed forms: undamped Hertz (restitution 1, contact time,
  maximum overlap) and Thornton & Ning (restitution, maximum overlap from the energy balance),
- the steady discharge rate of a small hopper against a fine-dt reference, beside the
  seed-to-seed standard error of that rate,
against the wall time each cost. And disks between plates (``plate_run``): a hopper narrow
enough to jam, at the disks' default dt and at dt/2, so that the discharge rate, the number of
jams and the time the flow stands still are shown not to be the time step's doing.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import replace

import numpy as np
import pandas as pd

from . import materials as mat
from .analysis.flux import downtime_intervals, steady_area_rate
from .collide import collide
from .contact.units import time_step_safety
from .engine.simulation import ContactModel, SimulationError, particle_mass_inertia
from .io.netcdf import to_dataset
from .scene import config as scene_config
from .scene.discharge import run_discharge
from .thesis import SMALL_DIAMETER_M as D_SMALL


def thornton_ning_max_overlap(speed, f_yield, kn, m_star):
    """Largest overlap of a Thornton & Ning impact: the impact energy equals the loading work."""
    a_y = mat.yield_overlap(f_yield, kn)
    k_y = 1.5 * f_yield / a_y
    e = 0.5 * m_star * speed**2
    e_y = 0.4 * f_yield * a_y  # Hertz work up to yield
    if e <= e_y:
        return (e / (0.4 * kn)) ** 0.4  # still elastic: (2/5) k_n alpha^(5/2) = e
    # F_y x + k_y x^2 / 2 = e - e_y for x = alpha - alpha_y
    x = (-f_yield + math.sqrt(f_yield**2 + 2 * k_y * (e - e_y))) / k_y
    return a_y + x


def collision_study(integrator, safety, speeds=(0.1, 0.5, 2.0), diameter=D_SMALL):
    """Relative errors of one integrator/safety on the binary collision, and the wall time."""
    rows = []
    r = diameter / 2
    m = float(particle_mass_inertia(r, 1035.0)[0])
    collide(ContactModel(friction=0.0, wall_friction=0.0, yield_force=1.0), diameter, speed=0.5,
            integrator=integrator)  # warm-up: the first call pays for loading the compiled kernels
    m_star, r_star = m / 2, r / 2
    for v in speeds:
        for law in ("hertz", "thornton_ning"):
            c = ContactModel(model="elastic" if law == "hertz" else "plastic", friction=0.0, wall_friction=0.0)
            kn = mat.hertz_stiffness(c.e_star_pp, r_star)
            if law == "thornton_ning":
                # V_i / V_y = 20 at every speed: a deep plastic impact.
                v_y = v / 20
                c = replace(c, yield_force=(5 * m_star * v_y**2 * kn ** (2 / 3) / 4) ** 0.6)
            t0 = time.perf_counter()
            try:  # the scene's time-step policy at this safety, for this pair and speed
                res = collide(c, diameter, speed=v, integrator=integrator, safety=safety)
            except SimulationError as exc:
                rows.append(dict(integrator=integrator, safety=safety, law=law, speed=v,
                                 stable=False, note=str(exc)[:120]))
                continue
            wall = time.perf_counter() - t0
            if law == "hertz":
                e_exact = 1.0
                tc_exact = mat.hertz_contact_time(m_star, r_star, c.e_star_pp, v)
                a_exact = mat.hertz_max_overlap(m_star, r_star, c.e_star_pp, v)
                err_tc = abs(res.contact_time / tc_exact - 1)
            else:
                e_exact = mat.thornton_ning_restitution(v, v / 20)
                a_exact = thornton_ning_max_overlap(v, c.yield_force, kn, m_star)
                err_tc = np.nan  # no closed form for the plastic contact time
            rows.append(dict(integrator=integrator, safety=safety, law=law, speed=v, dt=res.dt, stable=True,
                             err_restitution=abs(res.restitution / e_exact - 1), err_contact_time=err_tc,
                             err_max_overlap=abs(res.max_overlap / a_exact - 1), wall_time=wall,
                             steps=res.steps, note=""))
    return pd.DataFrame(rows)


def disk_collision_study(integrator, safety, speeds=(0.1, 0.5, 1.0, 2.0), diameter=D_SMALL,
                         target=0.7, at_speed=0.5, thickness=0.0032):
    """Relative errors of one integrator/safety on the disks' damped binary collision (the
    elastic law, β for restitution ``target`` at ``at_speed`` on the pair, as the calibration's
    scenes have it), pair and wall, against the same law integrated to 1e-11
    (``contact.units.head_on``): restitution, contact time and peak overlap."""
    from .contact.units import calibrated, head_on, reference_pair

    c = calibrated(ContactModel(model="elastic", friction=0.0, wall_friction=0.0), target, at_speed,
                   diameter=diameter, shape="disk", thickness=thickness)
    rows = []
    for wall in (False, True):
        m_star, r_star, r_sum, e_star = reference_pair(c, diameter, None, wall, "disk", thickness)
        for v in speeds:
            e, t_c, a_max = head_on("elastic", "disk", c, v, m_star, r_star, r_sum, e_star, thickness)
            res = collide(c, diameter, speed=v, wall=wall, shape="disk", thickness=thickness,
                          integrator=integrator, safety=safety)
            rows.append(dict(integrator=integrator, safety=safety, wall=wall, speed=v, dt=res.dt,
                             restitution=e, err_restitution=abs(res.restitution / e - 1),
                             err_contact_time=abs(res.contact_time / t_c - 1),
                             err_max_overlap=abs(res.max_overlap / a_max - 1)))
    return pd.DataFrame(rows)


DISCHARGE_SCENE = {
    "container": {"width": 0.12, "height": 0.3},
    "hopper": {"angle": 60.0, "opening": 0.035},
    "particles": {"count": 400},
    "time": {"max_time": 20.0},
    "output": {"frames_per_second": 0, "forces_at_jams": 0, "force_times": []},
}


def merged_scene(overrides: dict, base: dict | None = None) -> dict:
    """The verification hopper (or ``base``) with a workflow config's overrides merged in (one
    level deep)."""
    scene = copy.deepcopy(DISCHARGE_SCENE if base is None else base)
    for k, v in (overrides or {}).items():
        scene[k] = {**scene.get(k, {}), **v} if isinstance(v, dict) else v
    return scene


def discharge_run(integrator, safety, seed, scene=None):
    """Steady area rate (m^2/s) of the small verification hopper, and the wall time."""
    base = copy.deepcopy(scene or DISCHARGE_SCENE)
    base.setdefault("time", {}).update(integrator=integrator, safety=float(safety))
    base["seed"] = int(seed)
    cfg = scene_config.resolve(base)
    t0 = time.perf_counter()
    try:
        rec = run_discharge(cfg, progress=False)
    except SimulationError as exc:
        return dict(integrator=integrator, safety=safety, seed=seed, stable=False, note=str(exc)[:160])
    ds = to_dataset(rec)
    return dict(integrator=integrator, safety=safety, seed=seed, stable=True, dt=rec.dt,
                rate=steady_area_rate(ds), empty_time=rec.empty_time, jams=len(rec.jam_time),
                wall_time=time.perf_counter() - t0, note="")


def discharge_errors(runs: pd.DataFrame, reference: tuple) -> pd.DataFrame:
    """Per (integrator, safety): |mean rate - reference mean| / reference mean, beside the
    standard error of the mean over seeds (the statistical error), and the mean wall time."""
    ref_int, ref_safety = reference
    ref = runs[(runs.integrator == ref_int) & np.isclose(runs.safety, ref_safety) & runs.stable]
    ref_mean = ref.rate.mean()
    rows = []
    for (integ, s), g in runs.groupby(["integrator", "safety"]):
        ok = g[g.stable & np.isfinite(g.rate)]
        if len(ok) < len(g) or len(ok) == 0:
            rows.append(dict(integrator=integ, safety=s, stable=False, dt_error=np.nan, stat_error=np.nan,
                             wall_time=np.nan, seeds=len(g)))
            continue
        rows.append(dict(integrator=integ, safety=s, stable=True, dt=ok.dt.mean(),
                         dt_error=abs(ok.rate.mean() / ref_mean - 1),
                         stat_error=ok.rate.std(ddof=1) / math.sqrt(len(ok)) / ref_mean,
                         wall_time=ok.wall_time.mean(), seeds=len(ok),
                         is_reference=(integ == ref_int and np.isclose(s, ref_safety))))
    return pd.DataFrame(rows)


def choose_safety(collisions: pd.DataFrame, discharge: pd.DataFrame, integrator="verlet", tol=0.01):
    """The largest (cheapest) safety whose collision errors are all below ``tol`` and whose
    discharge-rate time-step error is below the statistical error (the reference excluded)."""
    best = None
    for s in sorted(discharge[discharge.integrator == integrator].safety):
        col = collisions[(collisions.integrator == integrator) & np.isclose(collisions.safety, s)]
        dis = discharge[(discharge.integrator == integrator) & np.isclose(discharge.safety, s)]
        if col.empty or dis.empty or not col.stable.all() or not dis.stable.all():
            continue
        worst = np.nanmax(col[["err_restitution", "err_contact_time", "err_max_overlap"]].to_numpy())
        d = dis.iloc[0]
        if worst < tol and (d.get("is_reference", False) or d.dt_error < d.stat_error):
            best = s
    return best


# Disks between plates with static face friction (docs/model/plate-friction.md), in a hopper
# whose opening (2.2 cm, some three and a half diameters) jams: the case where the plates may
# decide how long a jam stands. Released by taps, at most eight in a row that release nothing.
PLATE_SCENE = {
    "container": {"width": 0.08, "height": 0.2},
    "hopper": {"angle": 60.0, "opening": 0.022},
    "particles": {"count": 150, "shape": "disk"},
    "material": {"model": "elastic"},
    "plates": {"friction": 0.5, "load": 0.2},
    "jam": {"window": 0.1, "max_failed_kicks": 8},
    "time": {"max_time": 4.0},
    "output": {"frames_per_second": 0, "forces_at_jams": 0, "force_times": []},
}
PLATE_DT_FACTORS = (1.0, 0.5)  # the default step and half of it


def stop_time(jam_time, restart_time, end_time) -> float:
    """s the flow stood still: each jam to the tap that released it, and a last jam that none
    released to the end of the run."""
    stops = downtime_intervals(jam_time, restart_time)
    total = float(np.sum(stops[:, 1] - stops[:, 0])) if len(stops) else 0.0
    if len(jam_time) > len(stops):
        total += end_time - float(jam_time[-1])
    return total


def plate_run(dt_factor, seed, scene=None) -> dict:
    """One discharge of the plates case at dt_factor times the disks' default step: the steady
    area rate (m^2/s), the jams, the total stop time (``stop_time``) and the wall time."""
    base = copy.deepcopy(scene or PLATE_SCENE)
    shape = base.get("particles", {}).get("shape", "sphere")
    model = base.get("material", {}).get("model", scene_config.resolve({})["material"]["model"])
    safety = time_step_safety(model, shape) * float(dt_factor)
    base.setdefault("time", {}).update(integrator="verlet", safety=safety)
    base["seed"] = int(seed)
    cfg = scene_config.resolve(base)
    t0 = time.perf_counter()
    row = dict(dt_factor=float(dt_factor), seed=int(seed), safety=safety)
    try:
        rec = run_discharge(cfg, progress=False)
    except SimulationError as exc:
        return dict(row, stable=False, note=str(exc)[:160])
    ds = to_dataset(rec)
    return dict(row, stable=True, dt=rec.dt, rate=steady_area_rate(ds), jams=len(rec.jam_time),
                taps=len(rec.kick_time), stop_time=stop_time(rec.jam_time, rec.restart_time, rec.end_time),
                status=rec.status, out=len(rec.exit_time), end_time=rec.end_time,
                wall_time=time.perf_counter() - t0, note="")


def plate_dt_summary(runs: pd.DataFrame) -> pd.DataFrame:
    """Per time step of the plates case: the seed-averaged rate, jam count and stop time with
    their standard errors, and for each finer step its difference from the coarsest over the
    two means' combined standard error (|z| below 2: no difference the seeds resolve)."""
    rows = []
    for f, g in sorted(runs.groupby("dt_factor"), key=lambda x: -x[0]):
        ok = g[g.stable.astype(bool)]
        n = len(ok)
        row = dict(dt_factor=f, dt=ok.dt.mean() if n else np.nan, seeds=len(g), stable=n == len(g),
                   permanent=int((ok.status == "jammed").sum()) if n else 0)
        for name in ("rate", "jams", "stop_time"):
            x = ok[name].to_numpy(float)
            x = x[np.isfinite(x)]
            row[name] = x.mean() if x.size else np.nan
            row[f"{name}_se"] = x.std(ddof=1) / math.sqrt(x.size) if x.size > 1 else np.nan
        row["wall_time"] = ok.wall_time.sum() if n else np.nan
        rows.append(row)
    out = pd.DataFrame(rows)
    for name in ("rate", "jams", "stop_time"):
        ref, ref_se = out[name].iloc[0], out[f"{name}_se"].iloc[0]
        se = np.sqrt(out[f"{name}_se"] ** 2 + ref_se ** 2)
        out[f"{name}_z"] = np.where(se > 0, (out[name] - ref) / se, 0.0)
    return out
