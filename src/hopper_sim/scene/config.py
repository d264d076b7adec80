"""Scene config: YAML with the thesis defaults, validated before anything runs."""

from __future__ import annotations

import copy
import math
import re
import sys
import warnings
from importlib import resources

import jsonschema
import numpy as np
import yaml

from ..contact.units import NORMAL_LAWS
from ..errors import ParameterError

RANDOM_CLOSE_PACKING_2D = 0.82  # settled area fraction of the bidisperse fill (measured, bench bed)


class Loader(yaml.SafeLoader):
    """Safe YAML with YAML 1.2 floats, so that 4.8e6 is a number (YAML 1.1 wants 4.8e+6)."""


Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def load_yaml(text):
    return yaml.load(text, Loader=Loader)


def _schema():
    return load_yaml(resources.files(__package__).joinpath("scene.schema.yaml").read_text())


SCHEMA = _schema()


def _fill_defaults(node, schema):
    for key, sub in schema.get("properties", {}).items():
        if key not in node and "default" in sub:
            node[key] = copy.deepcopy(sub["default"])
        if isinstance(node.get(key), dict):
            _fill_defaults(node[key], sub)
    return node


def _key(path) -> str:
    """A config path as the user writes it: particles.diameters[1]."""
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(top level)"


def _types(s) -> str:
    t = s["type"]
    return " or ".join(t) if isinstance(t, list) else t


def _describe(error):
    key = _key(error.absolute_path)
    v, s = error.validator, error.schema
    allowed = {
        "enum": lambda: f"allowed: {', '.join(map(repr, s['enum']))}",
        "type": lambda: f"allowed type: {_types(s)}",
        "minimum": lambda: f"allowed: >= {s['minimum']}",
        "maximum": lambda: f"allowed: <= {s['maximum']}",
        "exclusiveMinimum": lambda: f"allowed: > {s['exclusiveMinimum']}",
        "exclusiveMaximum": lambda: f"allowed: < {s['exclusiveMaximum']}",
        "additionalProperties": lambda: f"allowed keys: {', '.join(sorted(s.get('properties', {})))}",
        "minItems": lambda: f"allowed: at least {s['minItems']} items",
    }.get(v, lambda: error.message)()
    if v == "additionalProperties":
        unknown = sorted(set(error.instance) - set(s.get("properties", {})))
        return f"{key}: unknown key(s) {', '.join(map(str, unknown))}; {allowed}"
    return f"{key} = {error.instance!r} is invalid; {allowed}"


def _non_finite(node, path=()):
    """Every NaN or infinity in the config (YAML .nan, .inf, 1e400), with its key."""
    if isinstance(node, float) and not math.isfinite(node):
        yield f"{_key(path)} = {node!r} is invalid; allowed: a finite number"
    elif isinstance(node, dict):
        for k, v in node.items():
            yield from _non_finite(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _non_finite(v, path + (i,))


def _integers(node, schema):
    """Integral floats (300.0, 1e3) at integer keys become ints: the schema accepts them, the
    engine needs ints, and 300 and 300.0 must give the same resolved scene."""
    if isinstance(node, dict):
        for k, sub in schema.get("properties", {}).items():
            if k in node:
                node[k] = _integers(node[k], sub)
    elif isinstance(node, list) and "items" in schema:
        return [_integers(v, schema["items"]) for v in node]
    elif isinstance(node, float) and "integer" in schema.get("type", ()) and node.is_integer():
        return int(node)
    return node


def set_value(cfg, dotted, value):
    """--set a.b=value: value parsed as YAML (numbers, lists, null)."""
    node = cfg
    parts = dotted.split(".")
    if not all(parts):
        raise ParameterError(f"--set {dotted}=...: {dotted!r} is not a key; allowed: section.key, "
                             f"e.g. hopper.opening")
    for p in parts[:-1]:
        node = node.setdefault(p, {})
        if not isinstance(node, dict):
            raise ParameterError(f"--set {dotted}=...: {p} is not a section")
    if isinstance(value, str):
        try:
            value = load_yaml(value)
        except yaml.YAMLError as exc:
            raise ParameterError(f"--set {dotted}={value}: the value is not valid YAML "
                                 f"({_yaml_problem(exc)})") from None
    node[parts[-1]] = value
    return cfg


def resolve(raw: dict | None, overrides=()) -> dict:
    """Defaults filled, overrides ('key=value') applied, schema and physics checked.

    Every check runs here, before anything is computed, so that ``hopper-sim validate``,
    ``hopper-sim run`` and the workflow's up-front check (``campaign.check_all``) refuse the
    same inputs with the same one-line message."""
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ParameterError(f"the scene config must be a mapping of keys to values, got "
                             f"{type(raw).__name__}")
    cfg = copy.deepcopy(raw)
    for item in overrides:
        if "=" not in item:
            raise ParameterError(f"--set {item!r}: expected key=value")
        k, v = item.split("=", 1)
        set_value(cfg, k.strip(), v)
    bad = list(_non_finite(cfg))
    if bad:
        raise ParameterError("; ".join(bad))
    errors = sorted(jsonschema.Draft202012Validator(SCHEMA).iter_errors(cfg),
                    key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        raise ParameterError("; ".join(_describe(e) for e in errors))
    cfg = _integers(cfg, SCHEMA)
    _fill_defaults(cfg, SCHEMA)
    check_scene(cfg)
    return cfg


def _yaml_problem(exc) -> str:
    """A YAML error on one line: where and what."""
    mark = getattr(exc, "problem_mark", None)
    what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    return f"line {mark.line + 1}, column {mark.column + 1}: {what}" if mark else what


def load(path, overrides=()) -> dict:
    """Read and resolve a scene file (``hopper-sim validate`` and ``run``); every problem with
    the file itself is one ParameterError line naming it.

    Beyond ``resolve``, the ``threads`` key is checked against what numba allows on this
    machine (``resolve`` alone does not: the workflow resolves scenes on a head node that may
    have fewer cores than the nodes that run them)."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except FileNotFoundError:
        raise ParameterError(f"scene config {path} does not exist") from None
    except IsADirectoryError:
        raise ParameterError(f"scene config {path} is a directory; allowed: a YAML file") from None
    except PermissionError:
        raise ParameterError(f"scene config {path} cannot be read (permission denied)") from None
    except UnicodeDecodeError as exc:
        raise ParameterError(f"scene config {path} is not a text file (byte {exc.start} is not "
                             f"UTF-8); allowed: a YAML file") from None
    except OSError as exc:
        raise ParameterError(f"scene config {path} cannot be read: {exc.strerror or exc}") from None
    try:
        raw = load_yaml(text)
    except yaml.YAMLError as exc:
        raise ParameterError(f"scene config {path} is not valid YAML ({_yaml_problem(exc)})") from None
    if raw is not None and not isinstance(raw, dict):
        raise ParameterError(f"scene config {path} must be a mapping of keys to values (or empty), "
                             f"got a YAML {type(raw).__name__}")
    cfg = resolve(raw, overrides)
    check_threads(cfg["threads"])
    return cfg


def max_threads() -> int:
    """The most threads numba allows in this process (numba.config.NUMBA_NUM_THREADS)."""
    import numba

    return int(numba.config.NUMBA_NUM_THREADS)


def check_threads(threads, name="threads"):
    top = max_threads()
    if not 1 <= threads <= top:
        raise ParameterError(f"{name} = {threads!r} is out of range: allowed 1 to {top} on this "
                             f"machine (numba.config.NUMBA_NUM_THREADS)")
    return threads


def hopper_area(cfg) -> float:
    """Area inside the container above the inclined walls, up to the container height (m^2)."""
    w, h = cfg["container"]["width"], cfg["container"]["height"]
    d, th = cfg["hopper"]["opening"], math.radians(cfg["hopper"]["angle"])
    funnel_h = 0.5 * (w - d) * math.tan(th)
    return w * h - 0.5 * (w - d) * funnel_h  # the two triangles below the inclined walls


def particle_area(cfg) -> float:
    p = cfg["particles"]
    frac = [f / math.fsum(p["fractions"]) for f in p["fractions"]]
    return p["count"] * sum(f * math.pi * (dd / 2) ** 2 for f, dd in zip(frac, p["diameters"]))


FRACTION_SUM_TOLERANCE = 1e-6


def check_scene(cfg):
    """Physical consistency the schema cannot express."""
    w, h = cfg["container"]["width"], cfg["container"]["height"]
    d = cfg["hopper"]["opening"]
    th = cfg["hopper"]["angle"]
    p = cfg["particles"]
    if d >= w:
        raise ParameterError(f"hopper.opening = {d} is invalid; allowed: 0 < opening < container.width = {w}")
    if len(p["diameters"]) != len(p["fractions"]):
        raise ParameterError(f"particles.fractions has {len(p['fractions'])} entries but "
                             f"particles.diameters has {len(p['diameters'])}; they must match")
    total = math.fsum(p["fractions"])
    if abs(total - 1.0) > FRACTION_SUM_TOLERANCE:
        raise ParameterError(f"particles.fractions = {p['fractions']!r} sum to {total:.10g}; allowed: "
                             f"number fractions that sum to 1 (within {FRACTION_SUM_TOLERANCE:g})")
    law = NORMAL_LAWS[cfg["material"]["model"]]
    if p["shape"] not in law.shapes:
        raise ParameterError(
            f"material.model = {law.name!r} is not defined for particles.shape = {p['shape']!r}: "
            f"allowed {', '.join(repr(n) for n, u in NORMAL_LAWS.items() if p['shape'] in u.shapes)}")
    if (p["density"] is None) == (p["total_mass"] is None):
        raise ParameterError("particles: give exactly one of density and total_mass (set the other to null)")
    check_placeable(cfg)
    funnel_h = 0.5 * (w - d) * math.tan(math.radians(th))
    if funnel_h >= h:
        raise ParameterError(f"hopper.angle = {th}: the inclined walls would rise {funnel_h:.3g} m, above "
                             f"container.height = {h} m; allowed: a smaller angle or a taller container")
    need = particle_area(cfg) / RANDOM_CLOSE_PACKING_2D
    have = hopper_area(cfg)
    if need > have:
        raise ParameterError(
            f"particles.count = {p['count']}: the fill needs {need:.4g} m^2 at a packing of "
            f"{RANDOM_CLOSE_PACKING_2D} but the container holds {have:.4g} m^2; allowed: fewer "
            f"particles or a larger container")
    if cfg["time"]["dt"] is not None and cfg["time"]["dt"] > 0.5 * cfg["time"]["check_interval"]:
        raise ParameterError(f"time.dt = {cfg['time']['dt']} is invalid; allowed: at most half of "
                             f"time.check_interval = {cfg['time']['check_interval']}")
    report = check_material(cfg)
    if cfg["time"]["dt"] is not None:
        check_user_dt(cfg, report)
    # Odd but legal: a narrow outlet is how a jam is studied, so only warn.
    small, large = min(p["diameters"]), max(p["diameters"])
    if d < small:
        warnings.warn(f"hopper.opening = {d} m is below the smallest particle diameter {small} m: no "
                      f"particle can leave, the run will jam at once", stacklevel=_caller_level())
    elif d < large:
        warnings.warn(f"hopper.opening = {d} m is below the largest particle diameter {large} m: "
                      f"those particles cannot leave and will block the outlet", stacklevel=_caller_level())
    return cfg


def largest_diameter(cfg) -> float:
    """The largest diameter the fill can draw: the largest mode with its uniform spread."""
    p = cfg["particles"]
    return max(p["diameters"]) * (1 + math.sqrt(3.0) * p["spread"])


def check_placeable(cfg):
    """The fill's rows (``build.place``) must take the largest particle somewhere: a shallow
    hopper's inclined walls keep it d / (2 sin(angle)) away, and below ``fill.smallest_fill_angle``
    no row of the container is wide enough (the placement would look for one for ever)."""
    from .fill import fill_angle_message, fits_a_row, row_half_width, smallest_fill_angle

    w, th, d = cfg["container"]["width"], cfg["hopper"]["angle"], cfg["hopper"]["opening"]
    gap, d_max = cfg["fill"]["gap"], largest_diameter(cfg)
    if not fits_a_row(row_half_width(math.inf, w, th, d, d_max, gap), d_max, gap):
        raise ParameterError(fill_angle_message(cfg, d_max, smallest_fill_angle(w, d_max, gap)))


# Keys the material's derived quantities (masses, stiffness, forces, time step) depend on, with
# their units, tried in this order when one of those quantities cannot be represented.
MATERIAL_KEYS = (("material.youngs", "Pa"), ("particles.density", "kg m-3"),
                 ("particles.total_mass", "kg"), ("walls.youngs", "Pa"),
                 ("material.yield_force", "N"), ("time.safety", ""), ("time.impact_speed", "m s-1"),
                 ("material.restitution.at_speed", "m s-1"), ("particles.thickness", "m"),
                 ("particles.diameters", "m"), ("time.check_interval", "s"), ("time.dt", "s"),
                 ("time.max_time", "s"), ("fill.max_time", "s"))
STEP_COUNTER = 2 ** 63  # the engine's step counter and a call's step count are 64-bit integers
# The most steps between two checks of the fill or the discharge: a signal takes effect at a
# check, so this bounds how long a stop request waits (dt = 1e-8 s at a 0.01 s check; the
# thesis' dt is 5e-5 s, steel's about 1e-6 s).
MAX_STEPS_PER_CHECK = 10 ** 6


def _get(cfg, dotted):
    node = cfg
    for k in dotted.split("."):
        node = node[k]
    return node


def _with(cfg, dotted, value):
    out = copy.deepcopy(cfg)
    *parents, last = dotted.split(".")
    node = out
    for k in parents:
        node = node[k]
    node[last] = value
    if dotted == "particles.total_mass":  # the two are exclusive: its default is the density's
        out["particles"]["density"] = _default("particles.density") if value is None else None
    elif dotted == "particles.density":
        out["particles"]["total_mass"] = None
    return out


def _default(dotted):
    node = SCHEMA
    for k in dotted.split("."):
        node = node["properties"][k]
    return node.get("default")


def _material_problem(cfg, radii):
    """What among the quantities a run derives from the material is not a finite, positive
    float of full precision (a normal one), as a phrase, or None; and the scene's time step
    report (``build.time_step_report``), None where it was not reached."""
    from ..contact.units import ContactModel, yield_force_for_restitution
    from ..materials import effective_modulus, hertz_stiffness, particle_mass_inertia
    from .build import density_of, time_step_report

    p, m, w, t = cfg["particles"], cfg["material"], cfg["walls"], cfg["time"]
    wall_e = math.inf if w["youngs"] is None else w["youngs"]
    sizes = np.unique(radii)
    stage, report = "the density", None
    try:
        with np.errstate(all="raise"):
            density = density_of(cfg, radii)
            quantities = [("the density particles.total_mass gives", density, "kg m-3")]
            stage = "the particle masses"
            masses, inertia = particle_mass_inertia(sizes, density, p["shape"], p["thickness"])
            quantities += [("the lightest particle's mass", float(np.min(masses)), "kg"),
                           ("the heaviest particle's mass", float(np.max(masses)), "kg"),
                           ("the smallest moment of inertia", float(np.min(inertia)), "kg m2")]
            stage = "the contact modulus"
            e_pp = effective_modulus(m["youngs"], m["poisson"], m["youngs"], m["poisson"])
            e_pw = effective_modulus(m["youngs"], m["poisson"], wall_e, w["poisson"])
            quantities += [("the contact modulus E*", e_pp, "Pa"),
                           ("the wall contact modulus E*", e_pw, "Pa")]
            stage = "the contact stiffness"
            r_big = float(sizes.max())
            stiff = hertz_stiffness(max(e_pp, e_pw), r_big)
            force = stiff * r_big ** 1.5  # the force of an overlap of a radius
            softest = hertz_stiffness(min(e_pp, e_pw), float(sizes.min()))
            quantities += [("the contact stiffness", softest, "N m-1.5"),
                           ("the contact force at an overlap of a radius", force, "N"),
                           ("the acceleration that force gives", force / float(np.min(masses)),
                            "m s-2")]
            stage = "the time step"
            report = time_step_report(cfg, radii, density)
            quantities += [("the contact time", report.hertz_time, "s"),
                           ("the Rayleigh time", report.rayleigh_time, "s"),
                           ("the time step", report.dt, "s"),
                           ("1 / the contact time", 1.0 / report.hertz_time, "s-1")]
            if m["model"] == "plastic" and m["yield_force"] is None:
                stage = "the yield force the restitution target calls for"
                d_ref = p["diameters"][int(np.argmax(p["fractions"]))]
                ref = ContactModel(model="plastic", youngs=m["youngs"], poisson=m["poisson"],
                                   density=density, wall_youngs=wall_e, wall_poisson=w["poisson"])
                f_y = yield_force_for_restitution.__wrapped__(  # closed form; not stored on disk
                    ref, m["restitution"]["target"], m["restitution"]["at_speed"], diameter=d_ref,
                    shape=p["shape"], thickness=p["thickness"])
                quantities.append((stage, f_y, "N"))
    except (ArithmeticError, FloatingPointError, ValueError) as exc:
        if isinstance(exc, ParameterError):
            return f"{stage} cannot be computed", report
        return f"computing {stage} over- or underflows a float", report
    for what, value, unit in quantities:
        if not (math.isfinite(value) and value >= sys.float_info.min):
            return f"{what} is {value:.3g} {unit}, not a finite positive number of full precision", report
    dt = report.dt if t["dt"] is None else t["dt"]  # a user's own: check_user_dt checks it
    if dt > 0.5 * t["check_interval"]:
        return (f"the time step is {dt:.3g} s, above half of time.check_interval = "
                f"{t['check_interval']} s"), report
    steps = (cfg["fill"]["max_time"] + t["max_time"]) / dt
    if not steps < STEP_COUNTER:
        return (f"the run would take {steps:.3g} steps of {dt:.3g} s, past the engine's "
                f"64-bit step counter"), report
    from .fill import SETTLE_CHECK

    between = max(t["check_interval"], SETTLE_CHECK) / dt
    if between > MAX_STEPS_PER_CHECK:
        return (f"the time step of {dt:.3g} s makes {between:.3g} steps between two checks "
                f"(time.check_interval = {t['check_interval']} s, the fill's {SETTLE_CHECK} s), "
                f"more than the {MAX_STEPS_PER_CHECK:.0e} a stop signal may wait for"), report
    return None, report


_TRIAL_ERRORS = (ArithmeticError, ValueError, TypeError, IndexError)


def check_material(cfg):
    """The masses, contact moduli, stiffness, forces, time step and calibrated yield force a
    run derives from the material (``_material_problem``) must be finite, positive and of full
    precision, the time step within half a check, the run's steps countable; the error names
    the key to change (the first of MATERIAL_KEYS whose default cures it) and, where it is one
    number, the values allowed with the others as they are. Returns the scene's time step
    report, for the check of a user's dt."""
    from .build import population

    radii = population(cfg, np.random.default_rng(cfg["seed"]))
    problem, report = _material_problem(cfg, radii)
    if problem is None:
        return report
    for key, unit in MATERIAL_KEYS:
        value, default = _get(cfg, key), _default(key)
        if value == default or value is None:  # None: unset (the density beside a total mass)
            continue
        fixed = _with(cfg, key, default)
        try:
            trial = radii if key != "particles.diameters" else population(
                _with(fixed, "particles.fractions", _default("particles.fractions")),
                np.random.default_rng(cfg["seed"]))
            if _material_problem(fixed, trial)[0] is not None:
                continue
        except _TRIAL_ERRORS:  # that default does not fit the other keys: not the one to blame
            continue
        good = default
        if key == "particles.total_mass":  # unset by default: the mass the default density gives
            from ..materials import particle_mass_inertia

            p = cfg["particles"]
            good = float(particle_mass_inertia(radii, _default("particles.density"), p["shape"],
                                               p["thickness"])[0].sum())
        elif key == "time.dt":  # unset by default: a quarter of a check has few steps per check
            good = 0.25 * cfg["time"]["check_interval"]
        if isinstance(value, (int, float)) and isinstance(good, (int, float)) and value > 0 < good:
            edge = _edge(lambda x: _material_problem(_with(cfg, key, x), radii)[0] is None, good, value)
            side = "up to" if value > good else "down to"
            allowed = f"{key} {side} about {edge:.3g} {unit}".rstrip() + " with the other keys as they are"
        else:
            allowed = (f"{key} = {yaml.safe_dump(default, default_flow_style=True).split(chr(10))[0]} "
                       f"(its default) or a value that gives representable quantities")
        raise ParameterError(f"{key} = {value!r}: {problem}; allowed: {allowed}")
    raise ParameterError(f"material: {problem}; allowed: a material, particle size and density "
                         f"whose masses, forces and time step are finite positive numbers")


def _edge(good, lo, hi, iterations=60):
    """The value between ``lo`` (good) and ``hi`` (not) where ``good`` turns, by bisection of
    the logarithm; returns the last good value found."""
    a, b = math.log(lo), math.log(hi)
    for _ in range(iterations):
        mid = 0.5 * (a + b)
        if good(math.exp(mid)):
            a = mid
        else:
            b = mid
    return math.exp(a)


def _caller_level() -> int:
    """Point a warning at the first frame outside this module (the caller of resolve/load)."""
    import sys

    level, frame = 1, sys._getframe(1)
    while frame is not None and frame.f_globals.get("__name__") == __name__:
        level, frame = level + 1, frame.f_back
    return level


def check_user_dt(cfg, report):
    """The engine's check of a user time.dt (refused above its stability limit, warned about
    above twice the automatic step), run here before anything is built, with the engine's own
    rule and message, against the scene's time step ``report`` (``check_material``'s)."""
    from ..engine.timestep import check_user_dt as check_dt

    try:
        check_dt(float(cfg["time"]["dt"]), report, stacklevel=_caller_level())
    except ParameterError as exc:  # the engine's message, with the key as the config spells it
        msg = str(exc)
        raise ParameterError("time." + msg if msg.startswith("dt = ") else msg) from None
