"""Stability matrix: stiff and extreme cases, each run with the automatic time step.

Every case either runs to its end (energy bounded, overlaps reported) or stops early with a
clear error; a user dt above the stability limit is refused before anything runs. Outcomes:
``ok``, ``stopped`` (a SimulationError, its message kept) or ``refused`` (a ParameterError).
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np

from .bench import THESIS_DIAMETERS, THESIS_FRACTIONS
from .collide import calibrated, collide
from .engine.simulation import ContactModel, Engine, ParameterError, SimulationError
from .scene import config as scene_config
from .scene.discharge import run_discharge
from .scene.fill import draw_radii, place_in_rows
from .scene.geometry import box_walls
from .thesis import SMALL_DIAMETER_M, STANDARD_GRAVITY as G

STEEL = dict(youngs=2.0e11, poisson=0.3, density=7800.0)


def _mechanical_energy(eng):
    a = eng.alive
    return eng.kinetic_energy() + float(np.sum(eng.mass[a] * G * eng.pos[a, 1]))


def _box_bed(n, width, contact, radii=None, seed=0, **engine_kw):
    rng = np.random.default_rng(seed)
    if radii is None:
        radii = draw_radii(n, THESIS_DIAMETERS, THESIS_FRACTIONS, rng)
    pos, top = place_in_rows(radii, 0.0, width, 0.0, 0.0005, rng)
    return Engine(pos, radii, contact, walls=box_walls(width, top + 0.05), **engine_kw)


def _settle_case(eng, duration, drag=0.0):
    """Run a bed for ``duration`` s; energy drift relative to the potential energy it can lose."""
    e0 = _mechanical_energy(eng)
    scale = float(np.sum(eng.mass * G * (eng.pos[:, 1] - eng.radius)))
    eng.set_drag(drag)
    eng.run(int(round(duration / eng.dt)))
    drift = (_mechanical_energy(eng) - e0) / scale
    ok = drift < 1e-3
    return dict(outcome="ok" if ok else "energy grew", dt=eng.dt, energy_drift=drift,
                max_overlap=eng.max_overlap_seen, detail=f"{eng.n} particles, {eng.step} steps")


def stiffness(youngs, poisson=0.5, density=1035.0):
    def case():
        c = calibrated(ContactModel(youngs=youngs, poisson=poisson, density=density), 0.7, 0.5)
        eng = _box_bed(150, 0.06, c, threads=1)
        return _settle_case(eng, 0.1)
    return case


def impact(speed, material=None):
    def case():
        c = calibrated(ContactModel(friction=0.5, wall_friction=0.5, **(material or {})), 0.7, 0.5)
        res = collide(c, speed=speed, angle=30.0, wall=True)
        ok = res.restitution <= 1.0 + 1e-2 and math.isfinite(res.angular_velocity)
        return dict(outcome="ok" if ok else "energy grew", dt=res.dt, energy_drift=res.restitution**2 - 1,
                    max_overlap=res.max_overlap / (0.5 * SMALL_DIAMETER_M), detail=f"e = {res.restitution:.3f}")
    return case


def size_ratio(ratio):
    def case():
        c = calibrated(ContactModel(), 0.7, 0.5)
        rng = np.random.default_rng(0)
        small = 0.003
        radii = np.concatenate([np.full(4, small * ratio), np.full(300, small)])
        rng.shuffle(radii)
        eng = _box_bed(len(radii), 0.12, c, radii=radii, threads=1)
        return _settle_case(eng, 0.2, drag=0.0)
    return case


def dense_column(n=1200, width=0.04):
    """A column ~1.3 m tall of the thesis mixture on frictionless walls: the full weight reaches
    the bottom contacts. Settled under drag, then run without it."""
    def case():
        c = calibrated(ContactModel(wall_friction=0.0), 0.7, 0.5)
        eng = _box_bed(n, width, c, threads=1)
        from .scene.fill import settle

        settle(eng, 4.0, 1e-9, drag=20.0)
        out = _settle_case(eng, 0.1)
        out["detail"] += f", column {float(eng.pos[:, 1].max()):.2f} m tall"
        return out
    return case


TINY_HOPPER = {"container": {"width": 0.12, "height": 0.3}, "hopper": {"angle": 60.0, "opening": 0.035},
               "particles": {"count": 300}, "time": {"max_time": 15.0},
               "jam": {"window": 0.2, "max_failed_kicks": 4},
               "output": {"frames_per_second": 0, "forces_at_jams": 0, "force_times": []}}


def hopper(**sets):
    def case():
        cfg = scene_config.resolve(TINY_HOPPER, [f"{k}={v}" for k, v in sets.items()])
        rec = run_discharge(cfg, progress=False)
        return dict(outcome="ok", dt=rec.dt, energy_drift=np.nan, max_overlap=rec.max_overlap,
                    detail=f"{rec.status}, {len(rec.exit_time)}/{rec.radius.size} out, "
                           f"{len(rec.jam_time)} jams")
    return case


def user_dt(factor):
    """A user dt of ``factor`` times the automatic one, on a settling bed."""
    def case():
        c = calibrated(ContactModel(), 0.7, 0.5)
        probe = _box_bed(100, 0.05, c, threads=1)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            eng = _box_bed(100, 0.05, c, threads=1, dt=factor * probe.dt)
        out = _settle_case(eng, 0.1)
        if caught:
            out["detail"] += "; warned: " + str(caught[0].message)
        return out
    return case


CASES = {
    "stiffness 1 MPa": stiffness(1e6),
    "stiffness 4.8 MPa (thesis)": stiffness(4.8e6),
    "stiffness 1 GPa": stiffness(1e9),
    "stiffness 200 GPa (steel)": stiffness(**STEEL),
    "impact 1 m/s": impact(1.0),
    "impact 5 m/s": impact(5.0),
    "impact 10 m/s": impact(10.0),
    "impact 10 m/s, steel": impact(10.0, STEEL),
    "size ratio 10:1": size_ratio(10.0),
    "mu = 0": hopper(**{"friction.particle": 0.0, "friction.wall": 0.0}),
    "mu = 1": hopper(**{"friction.particle": 1.0, "friction.wall": 1.0}),
    "theta = 0": hopper(**{"hopper.angle": 0.0, "container.height": 0.4}),
    "theta = 80 (steepest)": hopper(**{"hopper.angle": 80.0, "container.width": 0.07, "container.height": 0.7,
                                       "particles.count": 200}),
    "opening below small diameter": hopper(**{"hopper.opening": 0.005}),
    "opening near container width": hopper(**{"hopper.opening": 0.11}),
    "dense column 1.3 m": dense_column(),
    "user dt 2.4x automatic": user_dt(2.4),
    "user dt 30x automatic": user_dt(30.0),
}


def slug(name) -> str:
    """A file-name form of a case name."""
    return "".join(c if c.isalnum() else "_" for c in name.lower()).strip("_").replace("__", "_")


SLUGS = {slug(n): n for n in CASES}


def run_case(name) -> dict:
    t0 = time.perf_counter()
    try:
        out = CASES[name]()
    except SimulationError as exc:
        out = dict(outcome="stopped", detail=str(exc))
    except ParameterError as exc:
        out = dict(outcome="refused", detail=str(exc))
    out.setdefault("dt", np.nan)
    out.setdefault("energy_drift", np.nan)
    out.setdefault("max_overlap", np.nan)
    return dict(case=name, wall_time=time.perf_counter() - t0, **out)
