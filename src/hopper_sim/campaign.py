"""The campaign's grid: which runs a workflow config asks for, their scenes and their cost.

The Snakefile stays thin: it asks this module for the run list, each run's scene, a cost
estimate for schedulers, and code fingerprints that make Snakemake rerun what a code change
touches (simulations when the physics changes, aggregates when the analysis does).
"""

from __future__ import annotations

import copy
import itertools
import math

import numpy as np

from .config_tree import deep_merge, free_parameters, set_dotted  # noqa: F401 (workflow, tests)
from .fingerprint import ANALYSIS, PHYSICS, code_fingerprint, result_scene, scene_hash  # noqa: F401 (workflow)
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


def model_study_runs(cfg) -> list[dict]:
    """Every run of the sub-model study (``model_study:``): each angle, opening, seed and variant
    (a partial scene config over the study's scene; the first is the reference)."""
    study = cfg.get("model_study")
    if not study:
        return []
    return [dict(angle=fmt(a), opening=fmt(d), seed=int(s), variant=k)
            for a, d, s, k in itertools.product(study["angles"], study["openings"],
                                                _seeds(study, "model_study"), range(len(study["variants"])))]


def model_study_scene(cfg, run, threads=1) -> dict:
    """The resolved scene of one sub-model study run: the study's scene (unset keys: the thesis
    scene's), its variant's keys, and the run's angle, opening and seed."""
    study = cfg["model_study"]
    base = deep_merge(study.get("scene"), study["variants"][run["variant"]].get("scene") or {})
    return _resolve_run(base, run["angle"], run["opening"], run["seed"], threads)


def _with_model(study_runs, scene_of, name):
    """(run, resolved scene) as ``_resolved`` gives them, each run with the model its scene
    resolved to: for the studies whose runs set the model through their scene keys."""
    for r, scene in _resolved(study_runs, scene_of, name):
        yield dict(r, model=scene["material"]["model"]), scene


def _model_study_scenes(cfg):
    return _with_model(model_study_runs(cfg), lambda r: model_study_scene(cfg, r),
                       lambda r: f"model_study.variants[{r['variant']}] at angle={r['angle']} "
                                 f"opening={r['opening']} seed={r['seed']}")


def model_study_run_files(cfg) -> dict:
    """{path: resolved scene} of the sub-model study's runs, in the campaign's run layout."""
    return _files(cfg, _model_study_scenes(cfg))


def model_variant_names(cfg) -> list[str]:
    """Each variant's ``name``, or its keys written out ('rolling.model=epsd2, ...'); the first,
    unnamed, is 'reference'."""
    from .config_tree import flatten_keys

    names = []
    for k, v in enumerate(cfg["model_study"]["variants"]):
        keys = flatten_keys(v.get("scene") or {})
        auto = ", ".join(f"{key}={val}" for key, val in sorted(keys.items())) or "reference"
        names.append(str(v.get("name") or ("reference" if k == 0 and not keys else auto)))
    return names


def model_study_listing(cfg) -> list[dict]:
    """One row per sub-model study run: variant (its name), angle, opening, seed, scene hash and
    path, to join with the study's runs table on the scene hash."""
    root, names = results_root(cfg), model_variant_names(cfg)
    return [dict(variant=names[r["variant"]], order=r["variant"], angle=float(r["angle"]),
                 opening=float(r["opening"]), seed=r["seed"], scene_hash=scene_hash(sc),
                 path=run_path(r, root, scene_hash(sc))) for r, sc in _model_study_scenes(cfg)]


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
                   _model_study_scenes, _calibration_scenes):
        for _ in scenes(cfg):
            pass


def scene_dt(scene) -> float:
    """The time step a run of this scene will use (its own dt, or the automatic one that
    ``scene.build.time_step_report`` gives the run's own fill)."""
    from .scene.build import density_of, population, time_step_report

    if scene["time"]["dt"] is not None:
        return float(scene["time"]["dt"])
    radii = population(scene, np.random.default_rng(scene["seed"]))
    return time_step_report(scene, radii, density_of(scene, radii)).dt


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
    """``scheduled_particle_steps`` of a resolved scene; one that stops after a fraction of its
    fill (``time.stop_after_fraction``) is scheduled for twice that fraction of the discharge."""
    n, opening = scene["particles"]["count"], scene["hopper"]["opening"]
    fraction = scene["time"].get("stop_after_fraction")
    if fraction is None:
        return scheduled_particle_steps(n, opening, dt)
    return n * (1.0 + 2.0 * fraction * expected_discharge_time(n, opening)) / dt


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

def calibration_design(cfg) -> list[dict]:
    """The design points of ``calibration:``: a seeded space-filling design over the free
    parameters' ranges (scipy.stats.qmc: Latin hypercube, or scrambled Sobol), as
    [{parameter key: value}], values rounded to 6 significant digits so that a path's scene
    spells them as the config does."""
    from scipy.stats import qmc

    cal = cfg["calibration"]
    params = free_parameters(cal)
    keys = list(params)
    lo = [float(params[k][0]) for k in keys]
    hi = [float(params[k][1]) for k in keys]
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
    if (cal.get("design") or {}).get("method") != "sequential":  # full size: no box correction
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
    check_calibration(cfg)
    if is_sequential(cfg):  # round 0; the later rounds come from its checkpoints (sequential_runs)
        return sequential_runs(cfg, 0)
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
    return _with_model(calibration_runs(cfg), lambda r: calibration_scene(cfg, r),
                       lambda r: f"calibration run point={r['point']} {r['values']} "
                                 f"angle={r['angle']} opening={r['opening']} seed={r['seed']}")


def calibration_run_files(cfg) -> dict:
    """{path: resolved scene} of the calibration's runs, in the campaign's run layout."""
    return _files(cfg, _calibration_scenes(cfg))


def calibration_listing(cfg) -> list[dict]:
    """One row per calibration run: point, role, angle, opening, seed, scene hash, path and the
    parameter values (NaN for the reference), to join with the runs table on the scene hash."""
    root = results_root(cfg)
    keys = list(free_parameters(cfg["calibration"]))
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
    scheduling estimate of ``expected_particle_steps`` at ``throughput`` per core; for a
    sequential design, its planned cost (``sequential_cost``)."""
    if is_sequential(cfg):
        return sequential_cost(cfg, throughput)
    scenes = calibration_run_files(cfg)
    total = sum(expected_particle_steps(sc, scene_dt(sc)) for sc in scenes.values())
    return {"runs": len(scenes), "particle_steps": total, "core_hours": total / throughput / 3600}


# --- The sequential design (calibration.design.method: sequential; docs/calibration.md) ---------
#
# One parameter on a log scale, in rounds: round 0 runs the design's initial values; the
# workflow's checkpoint calibration_round fits every run so far and proposes the next round (a
# small YAML file: its points, seeds per case and window length), until the parameter's interval
# is within the tolerance, the rounds are spent or the budget is. Every run is an ordinary
# campaign run (rule simulate, scene-hash paths), so finished runs and the checkpoints of
# interrupted ones are reused when the same command is run again.

SEQUENTIAL_DEFAULTS = dict(rounds=3, per_round=2, tolerance=0.2, min_spacing=0.05, budget_core_hours=12.0)
WINDOW_DEFAULTS = dict(below=0.035, start=0.05, length=0.2, rel_error=0.03, wake=0.5, longest=0.6)
NON_NEGATIVE = ("friction", "wedge", "load", "rolling", "restitution", "youngs")


def _fail(msg):
    raise scene_config.ParameterError(msg)


def check_calibration(cfg):
    """Refuse, with one line naming the key and what is allowed, a calibration that cannot run or
    cannot be fitted: a parameter range outside physics (a negative friction, load or wedge; a
    log-scale range that reaches 0), an empty design, a case with no runs (no seeds), no angle
    or opening, or (sequential design) a fitted case the experiment gives no value for."""
    cal = cfg["calibration"]
    design = cal.get("design", {}) or {}
    sequential = design.get("method") == "sequential"
    params = free_parameters(cal)
    if not params:
        _fail("calibration.parameters is empty: allowed one dotted scene key -> [low, high] or more")
    for k, rng in params.items():
        lo, hi = (float(v) for v in rng)
        if not lo < hi:
            _fail(f"calibration.parameters.{k} = [{lo:g}, {hi:g}]: the range must have low < high")
        if any(w in k for w in NON_NEGATIVE) and lo < 0:
            _fail(f"calibration.parameters.{k} = [{lo:g}, {hi:g}]: {k} is never negative; allowed 0 <= low < high")
        if sequential and lo <= 0:
            _fail(f"calibration.parameters.{k} = [{lo:g}, {hi:g}]: on a log scale (design.method: sequential) "
                  "allowed only 0 < low < high")
    for key in ("angles", "openings"):
        if not cal.get(key):
            _fail(f"calibration.{key} is empty: allowed a list of one {key[:-1]} or more"
                  + (" (two openings for a Beverloo fit)" if key == "openings" and not sequential else ""))
    if not sequential and len(cal["openings"]) < 2:
        _fail(f"calibration.openings = {cal['openings']}: the surrogate design needs two openings or more (m)")
    seeds = cal.get("seeds")
    if seeds is None or (isinstance(seeds, int) and seeds < 1) or (not isinstance(seeds, int) and not len(seeds)):
        _fail(f"calibration.seeds = {seeds!r}: every case needs runs; allowed a count of 1 or more, or a "
              "non-empty list of seeds")
    if sequential:
        if len(params) != 1:
            _fail(f"calibration.parameters has {len(params)} keys: the sequential design fits one "
                  "(log scale); allowed exactly one dotted scene key -> [low, high]")
        (k, (lo, hi)), = params.items()
        init = design.get("initial") or []
        if len(init) < 2:
            _fail(f"calibration.design.initial = {init}: the sequential design's round 0 is empty or a single "
                  f"point; allowed two values or more inside calibration.parameters.{k} = [{lo:g}, {hi:g}]")
        bad = [v for v in init if not float(lo) <= float(v) <= float(hi)]
        if bad:
            _fail(f"calibration.design.initial has {bad[0]:g} outside calibration.parameters.{k} = "
                  f"[{lo:g}, {hi:g}]: allowed values inside the range")
        if cal.get("observable", "flowing_time") not in ("flowing_time", "empty_time"):
            _fail(f"calibration.observable = {cal['observable']}: a sequential design compares whole discharges "
                  "(and windows at small openings); allowed flowing_time or empty_time")
        _check_targets(cal)
    elif int(design.get("points", 10)) < 3:
        _fail(f"calibration.design.points = {design.get('points')}: the design is empty or too small for "
              "a surrogate; allowed 3 or more")


def _check_targets(cal):
    """Every fitted case of a sequential design has an experimental value (line or quoted time)."""
    import pandas as pd

    from .analysis.calibration import sequential_targets

    cases = pd.DataFrame([dict(angle=float(a), opening=float(d)) for a in cal["angles"] for d in cal["openings"]])
    t = sequential_targets(cases)
    for (a, d), v in zip(zip(cases.angle, cases.opening), t):
        if not np.isfinite(v):
            _fail(f"calibration.angles/openings: the experiment gives no value at angle {a:g}, opening {d:g} "
                  "(lines at 15 and 60 deg, empty times at 60 deg / 4.5 cm and 0 deg / 2.9 cm): allowed fitted "
                  "cases at those angles; put others in calibration.checks")


def is_sequential(cfg) -> bool:
    cal = cfg.get("calibration") or {}
    return (cal.get("design") or {}).get("method") == "sequential"


def sequential_settings(cfg) -> dict:
    """The sequential design's settings, defaults filled: name, bounds, initial, rounds,
    per_round, tolerance (log10 width of the 95 % interval), min_spacing, budget_core_hours,
    discrepancy, seed_scatter, seed_tolerance, max_seeds and window (below, start, length,
    rel_error, wake, longest)."""
    from .analysis.calibration import DISCREPANCY, SEED_SCATTER

    cal = cfg["calibration"]
    design = cal["design"]
    (name, bounds), = free_parameters(cal).items()
    out = {k: design.get(k, v) for k, v in SEQUENTIAL_DEFAULTS.items()}
    out.update(name=name, bounds=tuple(map(float, bounds)), initial=[float(v) for v in design["initial"]],
               discrepancy=float(cal.get("discrepancy", DISCREPANCY)),
               seed_scatter=float(cal.get("seed_scatter", SEED_SCATTER)),
               seed_tolerance=float(cal.get("seed_tolerance", 0.03)), max_seeds=int(cal.get("max_seeds", 3)),
               window={**WINDOW_DEFAULTS, **(cal.get("window") or {})})
    return out


def per_round(settings, k) -> int:
    """Points round k (1, 2, ...) proposes: ``design.per_round``, one number for every round or
    a list, one per round after round 0 (its last entry for any round beyond it)."""
    p = settings["per_round"]
    return int(p if isinstance(p, int) else p[min(k, len(p)) - 1])


def _case_key(angle, opening):
    return f"{fmt(angle)}/{fmt(opening)}"


def sequential_runs(cfg, round_no=0, proposal=None, checks=False) -> list[dict]:
    """The runs of one round: round 0 the design's initial values, a later round the points of
    the previous round's ``proposal`` (its ``points``, ``seeds`` per case, ``window_length``), at
    every fitted case of ``calibration_cases``. With ``checks``, the check cases instead, once,
    at the ``estimate`` of ``proposal`` (the round that ended the design): a check is never
    fitted, so it is run where the model is, not at every point. A case whose opening is below
    ``window.below`` runs until its window is complete (``time.stop_after_fraction`` = window
    start + length)."""
    s = sequential_settings(cfg)
    cal = cfg["calibration"]
    w = s["window"]
    base_seeds = list(_seeds(cal, "calibration"))
    if checks:
        values, seeds, length = [proposal["estimate"]], {}, float(proposal["window_length"])
    elif round_no == 0:
        values, seeds, length = s["initial"], {}, float(w["length"])
    else:
        values, seeds, length = proposal["points"], proposal.get("seeds", {}), float(proposal["window_length"])
    out = []
    for i, v in enumerate(values):
        for case in calibration_cases(cfg):
            if (case["role"] == "check") != checks:
                continue
            n = int(seeds.get(_case_key(case["angle"], case["opening"]), len(base_seeds)))
            over = deep_merge(cal.get("model"), {})
            set_dotted(over, s["name"], float(v))
            windowed = float(case["opening"]) < float(w["below"])
            if windowed:
                set_dotted(over, "time.stop_after_fraction", round(float(w["start"]) + length, 6))
            for seed in (base_seeds + list(range(max(base_seeds) + 1, max(base_seeds) + 1 + n)))[:n]:
                out.append(dict(case, seed=int(seed), point=100 * round_no + i, round=round_no,
                                values={s["name"]: float(v)}, over=over,
                                window_start=float(w["start"]) if windowed else math.nan))
    return out


def _sequential_scenes(cfg, round_no=0, proposal=None, checks=False):
    return _with_model(sequential_runs(cfg, round_no, proposal, checks), lambda r: calibration_scene(cfg, r),
                       lambda r: f"calibration round {r['round']} point {r['values']} "
                                 f"angle={r['angle']} opening={r['opening']} seed={r['seed']}")


def sequential_round_files(cfg, round_no=0, proposal=None) -> dict:
    """{path: resolved scene} of one round's runs, in the campaign's run layout."""
    return _files(cfg, _sequential_scenes(cfg, round_no, proposal))


def sequential_check_files(cfg, proposals) -> dict:
    """{path: resolved scene} of the checks' runs at the estimate of the first done one of
    ``proposals`` (the rounds' files in order); none before the design is done."""
    done = [k for k, p in enumerate(proposals) if p.get("done")]
    if not done:
        return {}
    return _files(cfg, _sequential_scenes(cfg, done[0] + 1, proposals[done[0]], checks=True))


def sequential_listing(cfg, proposals=(), checks=False) -> list[dict]:
    """One row per run of round 0 and of the rounds the ``proposals`` (of rounds 0, 1, ... in
    order; a done one ends the list) ask for: round, point, role, angle, opening, seed, scene
    hash, path, window_start (NaN: whole discharge) and the parameter's value; with ``checks``
    (and a done last proposal) also the checks' runs at its estimate."""
    root = results_root(cfg)
    rows = []
    rounds = [(0, None, False)]
    for k, p in enumerate(proposals):
        if p.get("done"):  # the design ends here: its checks, if asked for, run at its estimate
            rounds += [(k + 1, p, True)] if checks else []
            break
        rounds.append((k + 1, p, False))
    for k, p, is_check in rounds:
        for r, scene in _sequential_scenes(cfg, k, p, is_check):
            h = scene_hash(scene)
            rows.append(dict(round=k, point=r["point"], role=r["role"], angle=float(r["angle"]),
                             opening=float(r["opening"]), seed=r["seed"], model=r["model"], scene_hash=h,
                             path=run_path(r, root, h), window_start=r["window_start"], **r["values"]))
    return rows


# What a full-size calibration run costs on a 2-core workstation, from measured runs: one thread
# computes 4.67 M particle-steps/s of disks (a conservative figure now: measured before the line
# contact's table, which made a disk step 1.37 times cheaper over the fill and the first 2 s of
# config/calibrated.yaml, benchmarks/disk_vs_sphere.py; the calibration's own runs.csv gives the
# new whole-run figure; the
# 60 deg / 4.5 cm run: 676 s, emptying in 16.43 s) and about 20 M of the thesis' spheres;
# at 2.9 cm the stops between a jam and the tap that freed it took 58 % of the
# simulated time (15 deg, mu_p kappa = 0.0125), so a run there simulates 1 / (1 - 0.58) = 2.4
# times its flowing time.
MEASURED_PARTICLE_STEPS_PER_CORE_S = {"disk": 4.67e6, "sphere": 2.0e7}
STOPPED_SHARE_SMALL_OPENING = 0.58
SMALL_OPENING = 0.035  # m: below it the stops are counted


def _flow_seconds(scene) -> float:
    """Seconds of flow a run of ``scene`` needs to empty its fill: the fill over the
    experiment's flux at its case (the calibration aims there), or over the thesis' plastic
    line where the experiment gives none."""
    import pandas as pd

    from .analysis.calibration import sequential_targets, total_mass_g

    h, n = scene["hopper"], scene["particles"]["count"]
    t = sequential_targets(pd.DataFrame([dict(angle=float(h["angle"]), opening=float(h["opening"]))]))[0]
    if not np.isfinite(t):
        return expected_discharge_time(n, h["opening"])
    return total_mass_g() / t * n / 8750.0


def measured_run_core_hours(scene) -> float:
    """Core-hours of one run of ``scene`` at the measured throughput of its shape: the fill (1 s
    of every particle), then its flowing seconds (``_flow_seconds``, times the measured stop
    factor below ``SMALL_OPENING``) with on average half its particles in the hopper (the part
    to ``time.stop_after_fraction`` f, with 1 - f/2 of them, for a run stopped there)."""
    n = scene["particles"]["count"]
    f = scene["time"].get("stop_after_fraction") or 1.0
    sim = f * _flow_seconds(scene)
    if scene["hopper"]["opening"] < SMALL_OPENING:
        sim /= 1.0 - STOPPED_SHARE_SMALL_OPENING
    steps = n * (1.0 + (1.0 - f / 2.0) * sim) / scene_dt(scene)
    return steps / MEASURED_PARTICLE_STEPS_PER_CORE_S[scene["particles"]["shape"]] / 3600.0


def _hours(scenes) -> float:
    return sum(measured_run_core_hours(sc) for sc in scenes)


def _steps(scenes) -> float:
    return sum(expected_particle_steps(sc, scene_dt(sc)) for sc in scenes)


def sequential_cost(cfg, throughput=PARTICLE_STEPS_PER_CORE_S) -> dict:
    """The planned cost of the sequential design: round 0 as given, and each later round at
    ``per_round`` points with the design's seeds and round 0's window (rounds that stop early
    cost less; more seeds where a case needs them come out of the budget, which the proposals
    keep to). ``core_hours``: at the measured throughput (``measured_run_core_hours``), what the
    budget is checked against; ``scheduled_core_hours``: the generous scheduling bound
    (``expected_particle_steps`` at ``throughput``), what cluster jobs ask for."""
    s = sequential_settings(cfg)
    first = sequential_round_files(cfg, 0)
    checks = _check_scenes(cfg)
    points = len(s["initial"]) + sum(per_round(s, k) for k in range(1, int(s["rounds"])))
    scale = points / len(s["initial"])
    return {"rounds": int(s["rounds"]), "points": points, "runs": int(round(len(first) * scale)) + len(checks),
            "round0_runs": len(first), "check_runs": len(checks),
            "core_hours": _hours(first.values()) * scale + _hours(checks),
            "core_hours_per_point": _hours(first.values()) / len(s["initial"]),
            "check_core_hours": _hours(checks),
            "scheduled_core_hours": (_steps(first.values()) * scale + _steps(checks)) / throughput / 3600,
            "particle_steps": _steps(first.values()) * scale + _steps(checks),
            "budget_core_hours": float(s["budget_core_hours"])}


def _check_scenes(cfg) -> list:
    """The checks' scenes as planned: once, at round 0's first value with its window (their
    cost hardly depends on where the estimate falls)."""
    s = sequential_settings(cfg)
    plan = dict(done=True, estimate=s["initial"][0], window_length=float(s["window"]["length"]))
    return list(sequential_check_files(cfg, [plan]).values())


def next_round(cfg, round_no, cal, proposals) -> dict:
    """What the checkpoint of round ``round_no`` writes, from its fit ``cal`` (a
    SequentialCalibration of every run so far) and the ``proposals`` of the rounds before it:
    the fit's summary and the next round (done, reason, points, seeds per case, window_length),
    kept within the rounds and the budget (the planned cost of the runs so far and of the next
    round: seeds are cut to one, then points, before the budget is passed)."""
    from .analysis.calibration import propose, window_length

    s = sequential_settings(cfg)
    name = s["name"]
    obs = cal.observations
    done_values = sorted(set(obs[name].astype(float)))
    nxt = propose(cal, done_values, per_round(s, round_no + 1), float(s["tolerance"]), float(s["min_spacing"]))
    if not nxt["done"] and round_no + 1 >= int(s["rounds"]):
        nxt = dict(nxt, done=True, points=[], reason=f"{s['rounds']} rounds run; {nxt['reason']}")
    # The window: long enough for the requested error at the dispersion the window runs measured.
    w = s["window"]
    c2 = obs.c2.to_numpy(float) if "c2" in obs else np.array([])
    c2 = c2[np.isfinite(c2)]
    fill = int(calibration_scene(cfg, sequential_runs(cfg, 0)[0])["particles"]["count"])
    length = (window_length(float(np.mean(c2)), float(w["rel_error"]), fill, float(w["start"]), float(w["longest"]))
              if c2.size else float(proposals[-1]["window_length"] if proposals else w["length"]))
    # Seeds: one where a case's run scatter is within the seed tolerance, more where it is not. A
    # windowed case's scatter is the one its next window will have (its length is set for it).
    seeds = {}
    for r in cal.cases.itertuples():
        scatter = r.scatter
        if r.opening < float(w["below"]) and c2.size:
            scatter = float(np.sqrt(np.mean(c2) / (length * fill)))
        # a case without a response (too few observed runs) gains nothing from seeds at a point
        need = int(np.ceil((scatter / s["seed_tolerance"]) ** 2 - 1e-9)) if np.isfinite(scatter) else 1
        seeds[_case_key(r.angle, r.opening)] = int(min(max(need, 1), s["max_seeds"]))
    # the checks run once the design is done: their cost is kept aside from the start
    spent = _hours(sequential_round_files(cfg, 0).values()) + _hours(_check_scenes(cfg))
    for k, p in enumerate(proposals):
        spent += _hours(sequential_round_files(cfg, k + 1, p).values())
    budget = float(s["budget_core_hours"])
    plan = dict(nxt, seeds=seeds, window_length=length)
    if not plan["done"]:
        def cost(p):
            return _hours(sequential_round_files(cfg, round_no + 1, p).values())
        if spent + cost(plan) > budget:
            plan["seeds"] = {k: 1 for k in seeds}
        while plan["points"] and spent + cost(plan) > budget:
            plan["points"] = plan["points"][:-1]
        if not plan["points"]:
            plan = dict(plan, done=True, reason=f"the budget ({s['budget_core_hours']:g} core-hours) is spent; "
                                                f"{nxt['reason']}")
    planned = spent + (0.0 if plan["done"] else cost(plan))
    est, (lo, hi) = cal.estimate[name], cal.interval[name]
    cases = [dict(angle=float(r.angle), opening=float(r.opening), role=r.role, target=float(r.target),
                  prediction=float(r.prediction), lo=float(r.lo), hi=float(r.hi), scatter=float(r.scatter),
                  runs=int(r.runs), censored=int(r.censored_runs), note=str(r.note))
             for r in cal.cases.itertuples()]
    return dict(round=int(round_no), parameter=name, estimate=float(est), interval=[float(lo), float(hi)],
                chi2_dof=float(cal.chi2 / cal.dof), chi2_dof_scatter_only=float(cal.chi2_scatter_only / cal.dof),
                discrepancy=float(cal.discrepancy), window_c2=float(np.mean(c2)) if c2.size else None,
                cases=cases, done=bool(plan["done"]), reason=plan["reason"],
                points=[float(v) for v in plan["points"]], seeds=plan["seeds"],
                window_length=float(plan["window_length"]),
                planned_core_hours=float(planned))
