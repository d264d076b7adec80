"""Dotted keys and overlays of a config tree: a scene, a study section, a preset.

Nothing here knows what the keys mean; the campaign, the calibration and the analysis share it.
"""

from __future__ import annotations

import copy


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


def flatten_keys(node, prefix=""):
    """Nested dict -> {dotted key: value}, in the dict's order."""
    out = {}
    for k, v in node.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.update(flatten_keys(v, key + "."))
        else:
            out[key] = v
    return out


def free_parameters(cal) -> dict:
    """The calibration's free parameters {dotted key: [low, high]}, less those an overlay set to
    null (its way to fix a parameter an earlier config file gave)."""
    return {k: v for k, v in (cal.get("parameters") or {}).items() if v is not None}
