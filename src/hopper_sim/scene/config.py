"""Scene config: YAML with the thesis defaults, validated before anything runs."""

from __future__ import annotations

import copy
import math
import re
import warnings
from importlib import resources

import jsonschema
import yaml

from ..contact.units import NORMAL_LAWS, time_step_safety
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
    if cfg["time"]["dt"] is not None:
        check_user_dt(cfg)
    # Odd but legal: a narrow outlet is how a jam is studied, so only warn.
    small, large = min(p["diameters"]), max(p["diameters"])
    if d < small:
        warnings.warn(f"hopper.opening = {d} m is below the smallest particle diameter {small} m: no "
                      f"particle can leave, the run will jam at once", stacklevel=_caller_level())
    elif d < large:
        warnings.warn(f"hopper.opening = {d} m is below the largest particle diameter {large} m: "
                      f"those particles cannot leave and will block the outlet", stacklevel=_caller_level())
    return cfg


def _caller_level() -> int:
    """Point a warning at the first frame outside this module (the caller of resolve/load)."""
    import sys

    level, frame = 1, sys._getframe(1)
    while frame is not None and frame.f_globals.get("__name__") == __name__:
        level, frame = level + 1, frame.f_back
    return level


def check_user_dt(cfg):
    """The engine's check of a user time.dt (refused above its stability limit, warned about
    above twice the automatic step), run here before anything is built, with the engine's own
    rule and message: the same particle sizes and density as ``build`` draws for this seed."""
    import numpy as np

    from ..engine.timestep import auto_time_step, check_user_dt
    from ..materials import particle_mass_inertia
    from .build import density_of, population

    p, m, w, t = cfg["particles"], cfg["material"], cfg["walls"], cfg["time"]
    radii = population(cfg, np.random.default_rng(cfg["seed"]))
    density = density_of(cfg, radii)
    sizes = np.unique(radii)
    masses, _ = particle_mass_inertia(sizes, density, p["shape"], p["thickness"])
    report = auto_time_step(sizes, masses, m["youngs"], m["poisson"], density, t["impact_speed"],
                            time_step_safety(m["model"], p["shape"], t["safety"]), math.inf if w["youngs"] is None else w["youngs"], w["poisson"],
                            with_walls=True, shape=p["shape"], thickness=p["thickness"])
    try:
        check_user_dt(float(t["dt"]), report, stacklevel=_caller_level())
    except ParameterError as exc:  # the engine's message, with the key as the config spells it
        msg = str(exc)
        raise ParameterError("time." + msg if msg.startswith("dt = ") else msg) from None
