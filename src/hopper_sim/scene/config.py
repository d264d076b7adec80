"""Scene config: YAML with the thesis defaults, validated before anything runs."""

from __future__ import annotations

import copy
import math
import re
from importlib import resources

import jsonschema
import yaml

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


def _describe(error):
    key = ".".join(str(p) for p in error.absolute_path) or "(top level)"
    v, s = error.validator, error.schema
    allowed = {
        "enum": lambda: f"allowed: {', '.join(map(repr, s['enum']))}",
        "type": lambda: f"allowed type: {s['type']}",
        "minimum": lambda: f"allowed: >= {s['minimum']}",
        "maximum": lambda: f"allowed: <= {s['maximum']}",
        "exclusiveMinimum": lambda: f"allowed: > {s['exclusiveMinimum']}",
        "exclusiveMaximum": lambda: f"allowed: < {s['exclusiveMaximum']}",
        "additionalProperties": lambda: f"allowed keys: {', '.join(sorted(s.get('properties', {})))}",
        "minItems": lambda: f"allowed: at least {s['minItems']} items",
    }.get(v, lambda: error.message)()
    if v == "additionalProperties":
        unknown = sorted(set(error.instance) - set(s.get("properties", {})))
        return f"{key}: unknown key(s) {', '.join(unknown)}; {allowed}"
    return f"{key} = {error.instance!r} is invalid; {allowed}"


def set_value(cfg, dotted, value):
    """--set a.b=value: value parsed as YAML (numbers, lists, null)."""
    node = cfg
    parts = dotted.split(".")
    for p in parts[:-1]:
        node = node.setdefault(p, {})
        if not isinstance(node, dict):
            raise ParameterError(f"{dotted}: {p} is not a section")
    node[parts[-1]] = load_yaml(value) if isinstance(value, str) else value
    return cfg


def resolve(raw: dict | None, overrides=()) -> dict:
    """Defaults filled, overrides ('key=value') applied, schema and physics checked."""
    cfg = copy.deepcopy(raw or {})
    if not isinstance(cfg, dict):
        raise ParameterError(f"the scene config must be a mapping, got {type(cfg).__name__}")
    for item in overrides:
        if "=" not in item:
            raise ParameterError(f"--set {item!r}: expected key=value")
        k, v = item.split("=", 1)
        set_value(cfg, k.strip(), v)
    errors = sorted(jsonschema.Draft202012Validator(SCHEMA).iter_errors(cfg),
                    key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        raise ParameterError("; ".join(_describe(e) for e in errors))
    _fill_defaults(cfg, SCHEMA)
    check_scene(cfg)
    return cfg


def load(path, overrides=()) -> dict:
    try:
        with open(path) as fh:
            raw = load_yaml(fh.read())
    except FileNotFoundError:
        raise ParameterError(f"scene config {path} does not exist")
    except yaml.YAMLError as exc:
        raise ParameterError(f"scene config {path} is not valid YAML: {exc}")
    return resolve(raw, overrides)


def hopper_area(cfg) -> float:
    """Area inside the container above the inclined walls, up to the container height (m^2)."""
    w, h = cfg["container"]["width"], cfg["container"]["height"]
    d, th = cfg["hopper"]["opening"], math.radians(cfg["hopper"]["angle"])
    funnel_h = 0.5 * (w - d) * math.tan(th)
    return w * h - 0.5 * (w - d) * funnel_h  # the two triangles below the inclined walls


def particle_area(cfg) -> float:
    p = cfg["particles"]
    frac = [f / sum(p["fractions"]) for f in p["fractions"]]
    return p["count"] * sum(f * math.pi * (dd / 2) ** 2 for f, dd in zip(frac, p["diameters"]))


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
    return cfg
