"""From a resolved scene config to a filled engine: population, material, walls, placement."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..contact.units import NORMAL_LAWS, ContactModel, calibrated, time_step_safety
from ..engine.simulation import Engine
from ..engine.timestep import TimeStepReport, auto_time_step
from ..materials import particle_mass_inertia
from ..errors import ParameterError
from .fill import (FillStopped, draw_radii, fill_angle_message, fits_a_row, row_half_width,
                   smallest_fill_angle)
from .geometry import hopper_walls
from ..thesis import STANDARD_GRAVITY as G


@dataclass
class Scene:
    cfg: dict
    engine: Engine
    wall_ids: dict
    contact: ContactModel
    placement_top: float


def population(cfg, rng):
    """Radii of the fill: the modes at their number fractions, with an optional uniform spread."""
    p = cfg["particles"]
    radii = draw_radii(p["count"], p["diameters"], p["fractions"], rng)
    if p["spread"] > 0:
        half = math.sqrt(3.0) * p["spread"]  # uniform with that relative standard deviation
        radii = radii * rng.uniform(1 - half, 1 + half, radii.size)
    return radii


def density_of(cfg, radii):
    p = cfg["particles"]
    if p["density"] is not None:
        return p["density"]
    unit_mass, _ = particle_mass_inertia(radii, 1.0, p["shape"], p["thickness"])
    return p["total_mass"] / float(unit_mass.sum())


def time_step_report(cfg, radii, density) -> TimeStepReport:
    """The scene's automatic time step (docs/model.md#time-step): ``auto_time_step`` over the
    distinct sizes of the fill ``radii``, pair by pair and against the walls, at the normal
    law's safety for the shape. The one function from a scene to its step: the config's check
    and the campaign's estimates call it, and ``build`` once, handing the report to the engine."""
    p, m, w, t = cfg["particles"], cfg["material"], cfg["walls"], cfg["time"]
    sizes = np.unique(radii)
    masses, _ = particle_mass_inertia(sizes, density, p["shape"], p["thickness"])
    return auto_time_step(sizes, masses, m["youngs"], m["poisson"], density, t["impact_speed"],
                          time_step_safety(m["model"], p["shape"], t["safety"]),
                          math.inf if w["youngs"] is None else w["youngs"], w["poisson"],
                          with_walls=True, shape=p["shape"], thickness=p["thickness"])


def contact_model(cfg, density):
    """The material of the config; the normal law's free coefficient (β, F_y or γ) from the
    restitution target where not given.

    The target is met on the pair of the most numerous size (the thesis' 0.602 cm beads)."""
    m, f, w, p = cfg["material"], cfg["friction"], cfg["walls"], cfg["particles"]
    r, pl = cfg["rolling"], cfg["plates"]
    contact = ContactModel(
        model=m["model"], youngs=m["youngs"], poisson=m["poisson"], density=density,
        wall_youngs=math.inf if w["youngs"] is None else w["youngs"], wall_poisson=w["poisson"],
        damping=m["damping"] or 0.0,
        yield_force=math.inf if m["yield_force"] is None else m["yield_force"],
        damping_ratio=m["damping_ratio"] or 0.0,
        friction=f["particle"], wall_friction=f["wall"], tangential=m["tangential"],
        tangential_reference_overlap=m["tangential_reference_overlap"],
        rolling=r["model"], rolling_friction=r["friction"],
        plate_friction=pl["friction"], plate_load=pl["load"],
        plate_wedge=pl["wedge"]).validate(p["shape"])
    given = m[NORMAL_LAWS[m["model"]].calibrated]
    if given is None:
        d_ref = p["diameters"][int(np.argmax(p["fractions"]))]
        contact = calibrated(contact, m["restitution"]["target"], m["restitution"]["at_speed"],
                             diameter=d_ref, shape=p["shape"], thickness=p["thickness"])
    return contact


def place(cfg, radii, rng, stop=None):
    """Rows inside the hopper above the plate, narrowing with the inclined walls below their top.

    ``stop()`` (if given) is asked before each row: True raises FillStopped. A particle that
    fits no row, even where the rows span the container (``fill.smallest_fill_angle``), is a
    ParameterError (``config.check_scene`` refuses such a scene first), never an endless loop."""
    w, th, d = cfg["container"]["width"], cfg["hopper"]["angle"], cfg["hopper"]["opening"]
    gap = cfg["fill"]["gap"]
    d_max = 2 * radii.max()
    row_h = d_max + gap
    widest = row_half_width(math.inf, w, th, d, d_max, gap)
    if radii.size and not fits_a_row(widest, d_max, gap):
        raise ParameterError(fill_angle_message(cfg, d_max, smallest_fill_angle(w, d_max, gap)))
    pos = np.empty((radii.size, 2))
    y, k = gap, 0
    while k < radii.size:
        if stop is not None and stop():
            raise FillStopped()
        half = row_half_width(y, w, th, d, d_max, gap)
        x = -half
        while k < radii.size and x + 2 * radii[k] + gap <= half:
            r = radii[k]
            jitter = rng.uniform(0.0, gap)
            pos[k] = (x + gap + r + 0.5 * jitter, y + r + rng.uniform(0.0, d_max - 2 * r + 0.5 * gap))
            x = pos[k, 0] + r + 0.5 * jitter
            k += 1
        y += row_h
    return pos, y


def build(cfg, stop=None) -> Scene:
    """The scene of a resolved config; ``stop()``, asked at each row of the placement, may
    stop it (FillStopped)."""
    rng = np.random.default_rng(cfg["seed"])
    radii = population(cfg, rng)
    density = density_of(cfg, radii)
    contact = contact_model(cfg, density)
    pos, top = place(cfg, radii, rng, stop)
    # The side walls reach the top of the placement if it is above the container's height.
    height = max(cfg["container"]["height"], top + 2 * radii.max())
    walls, ids = hopper_walls(cfg["container"]["width"], height, cfg["hopper"]["angle"],
                              cfg["hopper"]["opening"])
    t = cfg["time"]
    p, o = cfg["particles"], cfg["overlap"]
    eng = Engine(pos, radii, contact, walls=walls, shape=p["shape"], thickness=p["thickness"],
                 gravity=(0.0, -G), dt=t["dt"], time_step=time_step_report(cfg, radii, density),
                 skin=cfg["neighbor"]["skin"] * 2 * radii.min(),
                 skin_horizon=cfg["neighbor"]["horizon"], sort_every=cfg["neighbor"]["sort_every"],
                 sort_order=cfg["neighbor"]["sort_order"],
                 integrator=t["integrator"],
                 threads=cfg["threads"], chunks=cfg["chunks"], overlap_record=o["record"],
                 overlap_check=o["check"], overlap_limit=o["limit"],
                 speed_limit=10 * math.sqrt(2 * G * height) + 10 * cfg["jam"]["kick_speed"])
    return Scene(cfg, eng, ids, contact, top)
