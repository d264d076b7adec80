"""The campaign's grid: which runs a workflow config asks for, their scenes and their cost.

The Snakefile stays thin: it asks this module for the run list, each run's scene, a cost
estimate for schedulers, and code fingerprints that make Snakemake rerun what a code change
touches (simulations when the physics changes, aggregates when the analysis does).
"""

from __future__ import annotations

import copy
import itertools
import math

from .fingerprint import ANALYSIS, PHYSICS, code_fingerprint, scene_hash  # noqa: F401 (workflow)
from .scene import config as scene_config
from .thesis import PARTICLE_MASS_G as THESIS_PARTICLE_MASS_G

# Throughput of one core on a discharge run, fill included (particle-steps per second),
# measured on this project's 2-core reference machine: see docs/performance.md.
PARTICLE_STEPS_PER_CORE_S = 1.0e7


def fmt(x) -> str:
    """One spelling per number in paths: 30, 30.0 and numpy 30.0 all give '30'."""
    return f"{float(x):g}"


def runs(cfg) -> list[dict]:
    """Every (angle, opening, model, seed) the workflow config asks for, without duplicates."""
    g = cfg["grid"]
    out = {}
    for a, d, m, s in itertools.product(g["angles"], g["openings"], g["models"], g["seeds"]):
        out[(fmt(a), fmt(d), m, int(s))] = None
    for study in cfg.get("survival", []):
        for s in study["seeds"]:
            out[(fmt(study["angle"]), fmt(study["opening"]), study["model"], int(s))] = None
    snap = cfg["snapshot"]
    out[(fmt(snap["angle"]), fmt(snap["opening"]), snap["model"], int(snap["seed"]))] = None
    return [dict(angle=a, opening=d, model=m, seed=s) for a, d, m, s in out]


def results_root(cfg) -> str:
    """Each preset writes under its own folder: results/<preset.name>."""
    return f"results/{cfg['preset']['name']}"


def run_path(r, root, scene_hash) -> str:
    """A run lives at a path that names its grid values and the hash of its resolved scene, so
    that a run of another scene can never be taken for it."""
    return (f"{root}/runs/angle~{fmt(r['angle'])}/opening~{fmt(r['opening'])}/model~{r['model']}/"
            f"seed~{int(r['seed'])}/scene~{scene_hash}.nc")


def _resolved(study_runs, scene_of, name):
    """(run, resolved scene) of each run; a scene that does not resolve is refused with its run
    named first (``name(run)``)."""
    for r in study_runs:
        try:
            yield r, scene_of(r)
        except scene_config.ParameterError as exc:
            raise scene_config.ParameterError(f"{name(r)}: {exc}")


def _files(cfg, resolved) -> dict:
    """{path: resolved scene} of (run, scene) pairs, in the campaign's run layout."""
    root = results_root(cfg)
    return {run_path(r, root, scene_hash(scene)): scene for r, scene in resolved}


# A study's seed count beyond which its runs are refused: Snakemake plans every job of a DAG
# before it starts, and far fewer runs already take the cluster years (``study_cost``).
MAX_SEED_COUNT = 100_000


def _seeds(study, section):
    """A study's seeds: a count n means seeds 0 to n - 1 (at most MAX_SEED_COUNT)."""
    seeds = study["seeds"]
    if isinstance(seeds, int) and seeds > MAX_SEED_COUNT:
        raise scene_config.ParameterError(
            f"{section}.seeds = {seeds}: a campaign of that many runs cannot be planned; allowed: a "
            f"count from 1 to {MAX_SEED_COUNT}, or a list of seeds")
    return range(seeds) if isinstance(seeds, int) else seeds


def _resolve_run(base, angle, opening, seed, threads, model=None, jam=None) -> dict:
    """A base scene (unset keys: the thesis scene's) with one run's values, resolved."""
    scene = copy.deepcopy(base or {})
    scene.setdefault("hopper", {}).update(angle=float(angle), opening=float(opening))
    if model is not None:
        scene.setdefault("material", {})["model"] = model
    if jam:
        scene.setdefault("jam", {}).update(copy.deepcopy(jam))
    scene["seed"] = int(seed)
    scene["threads"] = int(threads)
    return scene_config.resolve(scene)


def _grid_scenes(cfg):
    return _resolved(runs(cfg), lambda r: scene_for(cfg, **r),
                     lambda r: f"run angle={r['angle']} opening={r['opening']} model={r['model']} seed={r['seed']}")


def run_files(cfg) -> dict:
    """{path: resolved scene} of every run of the grid, the survival studies and the snapshot."""
    return _files(cfg, _grid_scenes(cfg))


def jamming_diameter(scene) -> float:
    """d of D/d in a jamming study: the number-weighted mean diameter of its scene's modes."""
    p = scene["particles"]
    return sum(f * d for f, d in zip(p["fractions"], p["diameters"])) / sum(p["fractions"])


def jamming_runs(cfg) -> list[dict]:
    """Every (angle, opening, model, seed) of the jam-probability study (``jamming:``): its own
    scene, each angle, each D/d (opening = D/d times the scene's mean diameter), each seed
    (a count n means seeds 0 to n - 1)."""
    study = cfg.get("jamming")
    if not study:
        return []
    # d and the model need only these two sections (the container is checked run by run)
    scene = study.get("scene") or {}
    base = scene_config.resolve(copy.deepcopy({k: scene[k] for k in ("particles", "material") if k in scene}))
    d = jamming_diameter(base)
    # The opening as its path spells it, so that the path and the scene name the same number.
    return [dict(angle=fmt(a), opening=fmt(r * d), model=base["material"]["model"], seed=int(s),
                 opening_m=float(fmt(r * d)), ratio=float(r))
            for a, r, s in itertools.product(study["angles"], study["openings_over_d"],
                                             _seeds(study, "jamming"))]


def jamming_scene(cfg, run, threads=1) -> dict:
    """The resolved scene of one jamming run: the study's scene (not the preset's ``scene:``)
    with the run's angle, opening and seed."""
    return _resolve_run(cfg["jamming"].get("scene"), run["angle"], run["opening_m"], run["seed"], threads)


def _jamming_scenes(cfg):
    try:
        study = jamming_runs(cfg)  # resolves the study's particles and material
    except scene_config.ParameterError as exc:
        raise scene_config.ParameterError(f"jamming.scene: {exc}")
    return _resolved(study, lambda r: jamming_scene(cfg, r),
                     lambda r: f"jamming run angle={r['angle']} D/d={r['ratio']:g} seed={r['seed']}")


def jamming_run_files(cfg) -> dict:
    """{path: resolved scene} of the jamming study's runs, in the campaign's run layout."""
    return _files(cfg, _jamming_scenes(cfg))


def release_runs(cfg) -> list[dict]:
    """Every run of the release-policy study (``release_study:``): each angle, opening, seed and
    release policy (a ``jam:`` section; the first is the reference), on the study's own scene."""
    study = cfg.get("release_study")
    if not study:
        return []
    return [dict(angle=fmt(a), opening=fmt(d), model=study["model"], seed=int(s), release=k)
            for a, d, s, k in itertools.product(study["angles"], study["openings"],
                                                _seeds(study, "release_study"),
                                                range(len(study["releases"])))]


def release_scene(cfg, run, threads=1) -> dict:
    """The resolved scene of one release-study run: the study's scene (unset keys: the thesis
    scene's), the run's angle, opening, model and seed, and its policy's ``jam:`` keys."""
    study = cfg["release_study"]
    return _resolve_run(study.get("scene"), run["angle"], run["opening"], run["seed"], threads,
                        model=run["model"], jam=study["releases"][run["release"]])


def release_order(cfg) -> list[str]:
    """The study's policies by their labels (``analysis.release_study.release_label``), the
    reference first."""
    from .analysis.release_study import release_label

    study = cfg["release_study"]
    r = dict(angle=study["angles"][0], opening=study["openings"][0], model=study["model"], seed=0)
    return [release_label(release_scene(cfg, dict(r, release=k))) for k in range(len(study["releases"]))]


def release_run_files(cfg) -> dict:
    """{path: resolved scene} of the release study's runs, in the campaign's run layout (a run
    whose scene equals a grid run's is that run: the same path)."""
    return _files(cfg, _release_scenes(cfg))


def _release_scenes(cfg):
    return _resolved(release_runs(cfg), lambda r: release_scene(cfg, r),
                     lambda r: f"release_study.releases[{r['release']}] at angle={r['angle']} "
                               f"opening={r['opening']} seed={r['seed']}")


def full_size_runs(cfg) -> list[dict]:
    """Every run of the full-size study (``full_size:``): each quoted case, model and seed on the
    thesis' own scene (43 cm, 8750 particles), so that the report sets its empty time beside the
    experiment's without scaling."""
    study = cfg.get("full_size")
    if not study:
        return []
    return [dict(angle=fmt(c["angle"]), opening=fmt(c["opening"]), model=m, seed=int(s))
            for c, m, s in itertools.product(study["cases"], study["models"], _seeds(study, "full_size"))]


def full_size_scene(cfg, run, threads=1) -> dict:
    """The resolved scene of one full-size run: the thesis scene with the study's ``scene:`` keys
    (output settings, say; never the preset's scaled-down ``scene:``) and the run's values."""
    return _resolve_run(cfg["full_size"].get("scene"), run["angle"], run["opening"], run["seed"],
                        threads, model=run["model"])


def _full_size_scenes(cfg):
    return _resolved(full_size_runs(cfg), lambda r: full_size_scene(cfg, r),
                     lambda r: f"full_size run angle={r['angle']} opening={r['opening']} "
                               f"model={r['model']} seed={r['seed']}")


def full_size_run_files(cfg) -> dict:
    """{path: resolved scene} of the full-size study's runs, in the campaign's run layout (a run
    whose scene equals a grid run's is that run: the same path)."""
    return _files(cfg, _full_size_scenes(cfg))


def scene_for(cfg, angle, opening, model, seed, threads=1) -> dict:
    """The resolved scene of one run: the preset's base scene with the run's grid values."""
    return _resolve_run(cfg.get("scene"), angle, opening, seed, threads, model=model)


def check_all(cfg):
    """Resolve every run's scene (grid, jamming, release, full-size studies and calibration) before any job
    starts: a bad value fails the whole workflow, naming the run. The run lists (``run_files``
    and its kin) make the same check as they resolve; this one needs no preset name or paths."""
    for scenes in (_grid_scenes, _jamming_scenes, _release_scenes, _full_size_scenes,
                   _calibration_scenes):
        for _ in scenes(cfg):
            pass


def scene_dt(scene) -> float:
    """The time step a run of this scene will use (its own dt, or the automatic one)."""
    from .engine.simulation import particle_mass_inertia
    from .contact.units import time_step_safety
    from .engine.timestep import auto_time_step

    t, p, m, w = scene["time"], scene["particles"], scene["material"], scene["walls"]
    if t["dt"] is not None:
        return float(t["dt"])
    radii = [d / 2 for d in p["diameters"]]
    density = p["density"]
    if density is None:  # from the total mass, with the number fractions
        unit, _ = particle_mass_inertia(radii, 1.0, p["shape"], p["thickness"])
        frac = [f / sum(p["fractions"]) for f in p["fractions"]]
        density = p["total_mass"] / (p["count"] * sum(f * u for f, u in zip(frac, unit)))
    masses, _ = particle_mass_inertia(radii, density, p["shape"], p["thickness"])
    wall_e = math.inf if w["youngs"] is None else w["youngs"]
    return auto_time_step(radii, masses, m["youngs"], m["poisson"], density, t["impact_speed"],
                          time_step_safety(m["model"], p["shape"], t["safety"]), wall_e, w["poisson"],
                          shape=p["shape"], thickness=p["thickness"]).dt


def expected_discharge_time(count, opening) -> float:
    """Seconds for ``count`` particles to leave an opening of ``opening`` m, from the thesis'
    plastic Beverloo line (flux^(2/3) = 5.3 (D/cm - 1.5)).

    Only a scheduling estimate: the opening is floored at 2.5 cm so narrow outlets are not
    estimated as never emptying."""
    d_cm = max(opening * 100, 2.5)
    flux_g = (5.3 * (d_cm - 1.5)) ** 1.5
    return count * THESIS_PARTICLE_MASS_G / flux_g


def scheduled_particle_steps(count, opening, dt) -> float:
    """Every particle for the fill (about 1 s) and for twice the expected discharge (jams, kicks,
    the last particles): a generous bound, for a job's time limit."""
    return count * (1.0 + 2.0 * expected_discharge_time(count, opening)) / dt


def expected_particle_steps(scene, dt) -> float:
    """``scheduled_particle_steps`` of a resolved scene."""
    return scheduled_particle_steps(scene["particles"]["count"], scene["hopper"]["opening"], dt)


def runtime_minutes(scene, dt, threads, throughput=PARTICLE_STEPS_PER_CORE_S) -> int:
    """A generous wall-time request for one run (for --executor slurm)."""
    seconds = expected_particle_steps(scene, dt) / (throughput * max(1, threads) ** 0.9)
    return int(math.ceil(3 * seconds / 60 + 5))


def memory_mb(scene) -> int:
    """Frames stream to disk, so memory does not grow with the run: the interpreter and numba
    (~1 GB with slack), the state, two sets of lists with history and the chunks' force
    buffers (~2 kB per particle), and the force snapshots held for the file."""
    n = scene["particles"]["count"]
    out = scene["output"]
    snapshots = len(out["force_times"]) + (50 if out["forces_at_jams"] is None else out["forces_at_jams"])
    return int(1000 + n * 2e-3 + snapshots * n * 3 * 100 / 1e6)



def study_cost(cfg) -> list[dict]:
    """What a preset asks for, part by part (grid, jamming, release and full-size studies) and angle
    by angle: runs and the scheduling estimate of their particle-steps (``expected_particle_steps``),
    every run once (a run two parts share counts for the first). The report turns it into
    core-hours with the throughput its own runs measured, and into an expected cost with the
    fraction of that estimate its own runs took, angle by angle."""
    seen, rows = set(), []
    for part, files in (("grid", run_files(cfg)), ("jamming", jamming_run_files(cfg)),
                        ("release_study", release_run_files(cfg)), ("full_size", full_size_run_files(cfg))):
        new = {path: scene for path, scene in files.items() if path not in seen}
        seen.update(new)
        by_angle = {}
        for sc in new.values():
            row = by_angle.setdefault(float(sc["hopper"]["angle"]), dict(runs=0, particle_steps=0.0))
            row["runs"] += 1
            row["particle_steps"] += expected_particle_steps(sc, scene_dt(sc))
        rows += [dict(part=part, angle=a, **r) for a, r in sorted(by_angle.items())] or \
            [dict(part=part, angle=float("nan"), runs=0, particle_steps=0.0)]
    return rows


# --- The calibration's designed runs (``calibration:``; snakemake -j2 calibrate) ----------------

def set_dotted(scene: dict, key: str, value) -> dict:
    """scene with ``key`` ('friction.particle') set to value, creating the sections on the way."""
    node = scene
    *path, last = key.split(".")
    for k in path:
        node = node.setdefault(k, {})
    node[last] = value
    return scene


def deep_merge(base: dict, over: dict) -> dict:
    """A copy of base with over's keys laid on it, section by section."""
    out = copy.deepcopy(base or {})
    for k, v in (over or {}).items():
        out[k] = deep_merge(out.get(k) or {}, v) if isinstance(v, dict) and isinstance(out.get(k), dict) \
            else copy.deepcopy(v)
    return out


def calibration_design(cfg) -> list[dict]:
    """The design points of ``calibration:``: a seeded space-filling design over the free
    parameters' ranges (scipy.stats.qmc: Latin hypercube, or scrambled Sobol), as
    [{parameter key: value}], values rounded to 6 significant digits so that a path's scene
    spells them as the config does."""
    from scipy.stats import qmc

    cal = cfg["calibration"]
    keys = list(cal["parameters"])
    lo = [float(cal["parameters"][k][0]) for k in keys]
    hi = [float(cal["parameters"][k][1]) for k in keys]
    for k, a, b in zip(keys, lo, hi):
        if not a < b:
            raise scene_config.ParameterError(f"calibration.parameters.{k} = [{a:g}, {b:g}]: the range "
                                              "must have low < high")
    design = cal.get("design", {})
    n, seed, method = int(design.get("points", 10)), int(design.get("seed", 0)), design.get("method", "lhs")
    sampler = (qmc.Sobol(len(keys), scramble=True, seed=seed) if method == "sobol"
               else qmc.LatinHypercube(len(keys), seed=seed))
    unit = sampler.random(n)
    pts = qmc.scale(unit, lo, hi)
    return [{k: float(f"{v:.6g}") for k, v in zip(keys, row)} for row in pts]


def calibration_cases(cfg) -> list[dict]:
    """The (angle, opening) cases every design point runs: the fitted ones (each angle with
    each opening) and the checks (``calibration.checks``, predicted but never fitted)."""
    cal = cfg["calibration"]
    cases = {(fmt(a), fmt(d)): "fit" for a, d in itertools.product(cal["angles"], cal["openings"])}
    for c in cal.get("checks", []):
        cases.setdefault((fmt(c["angle"]), fmt(c["opening"])), "check")
    out = [dict(angle=a, opening=d, role=r) for (a, d), r in cases.items()]
    _check_flux_ratios(cal, out)
    return out


def _check_flux_ratios(cal, cases):
    """Anchored box corrections must cover every case's angle, and the reference runs (the
    thesis' model, another model) then need their own: refused before any run starts."""
    import pandas as pd

    from .analysis.calibration import case_ratios, reference_ratio

    frame = pd.DataFrame(cases).astype({"angle": float, "opening": float})
    try:
        for key in ("flux_ratio", "reference_flux_ratio"):
            case_ratios(cal.get(key, 1.0), frame, f"calibration.{key}")
        if cal.get("reference", True):
            reference_ratio(cal)
    except ValueError as e:
        raise scene_config.ParameterError(str(e)) from None


def calibration_runs(cfg) -> list[dict]:
    """Every run of the calibration: each design point (and the reference, point -1: the base
    scene without the model's keys, i.e. the thesis' model where the base is the thesis scene)
    at each case and seed. Each run carries its scene overrides (``over``) and parameters."""
    cal = cfg.get("calibration")
    if not cal:
        return []
    points = [(-1, {})] if cal.get("reference", True) else []
    points += list(enumerate(calibration_design(cfg)))
    out = []
    for (p, values), case, s in itertools.product(points, calibration_cases(cfg),
                                                  _seeds(cal, "calibration")):
        over = {} if p < 0 else deep_merge(cal.get("model"), {})
        for k, v in values.items():
            set_dotted(over, k, v)
        out.append(dict(case, seed=int(s), point=p, values=values, over=over))
    return out


def calibration_scene(cfg, run, threads=1) -> dict:
    """The resolved scene of one calibration run: the study's scene (unset keys: the thesis
    scene's, not the preset's ``scene:``), the model's keys and the point's parameter values."""
    base = deep_merge(cfg["calibration"].get("scene"), run["over"])
    return _resolve_run(base, run["angle"], run["opening"], run["seed"], threads)


def _calibration_scenes(cfg):
    """(run, scene) of each calibration run, the run's model read from its resolved scene."""
    for r, scene in _resolved(calibration_runs(cfg), lambda r: calibration_scene(cfg, r),
                              lambda r: f"calibration run point={r['point']} {r['values']} "
                                        f"angle={r['angle']} opening={r['opening']} seed={r['seed']}"):
        yield dict(r, model=scene["material"]["model"]), scene


def calibration_run_files(cfg) -> dict:
    """{path: resolved scene} of the calibration's runs, in the campaign's run layout."""
    return _files(cfg, _calibration_scenes(cfg))


def calibration_listing(cfg) -> list[dict]:
    """One row per calibration run: point, role, angle, opening, seed, scene hash, path and the
    parameter values (NaN for the reference), to join with the runs table on the scene hash."""
    root = results_root(cfg)
    keys = list(cfg["calibration"]["parameters"])
    rows = []
    for r, scene in _calibration_scenes(cfg):
        h = scene_hash(scene)
        rows.append(dict(point=r["point"], role=r["role"], angle=float(r["angle"]),
                         opening=float(r["opening"]), seed=r["seed"], model=r["model"],
                         scene_hash=h, path=run_path(r, root, h),
                         **{k: r["values"].get(k, math.nan) for k in keys}))
    return rows


def calibration_cost(cfg, throughput=PARTICLE_STEPS_PER_CORE_S) -> dict:
    """Expected particle-steps and core-hours of the calibration's runs (each once), from the
    scheduling estimate of ``expected_particle_steps`` at ``throughput`` per core."""
    scenes = calibration_run_files(cfg)
    total = sum(expected_particle_steps(sc, scene_dt(sc)) for sc in scenes.values())
    return {"runs": len(scenes), "particle_steps": total, "core_hours": total / throughput / 3600}
