"""Hashes that say what a run is: of the package's own code (a change in the physics reruns
simulations and voids their checkpoints, a change in the analysis reruns tables and figures)
and of a resolved scene (a run's identity, less the keys that never change a result)."""

from __future__ import annotations

import hashlib
import json
from importlib import resources


def code_fingerprint(*parts) -> str:
    """Hash of the package files under ``parts`` (subpackages or modules of hopper_sim)."""
    h = hashlib.sha256()
    root = resources.files("hopper_sim")
    for part in parts:
        node = root.joinpath(part)
        files = sorted(p for p in _walk(node) if p.name.endswith((".py", ".yaml")))
        for f in files:
            h.update(str(f.name).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _walk(node):
    if node.is_file():
        yield node
        return
    for child in node.iterdir():
        if child.name != "__pycache__":
            yield from _walk(child)


# Of io/, only what writes a run file: the readers and their checks decide no result.
PHYSICS = ("engine", "contact", "scene", "collide.py", "materials.py", "memo.py", "thesis.py", "data",
           "io/netcdf.py", "io/frames.py")
# The physics code this process runs, hashed once, when this module is first imported (a run's
# own imports, before it starts). A run file and its checkpoints record this, not the files on
# disk when they are written: code edited or pulled while a run goes on is not the code it ran.
LOADED_PHYSICS_CODE = code_fingerprint(*PHYSICS)
# The subpackages that hold every jitted function and every global one reads: the key of the
# compiled-code cache (compiled_cache.py).
COMPILED = ("engine", "contact")
ANALYSIS = ("analysis", "calibration_rounds.py", "config_tree.py", "thesis.py", "data", "io")


# Scene keys that change how a run goes, never what it gives: left out of its identity.
# The skin and its horizon are among them: they decide how often the lists are rebuilt, and a
# rebuild changes nothing (every contact is in the list either way, rows are sorted, and
# particles that leave are parked).
NOT_RESULT_KEYS = (("threads",), ("output", "checkpoint_interval"), ("neighbor", "skin"),
                   ("neighbor", "horizon"))


def result_scene(cfg: dict) -> dict:
    """The scene as it decides the result: without the keys of NOT_RESULT_KEYS."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in cfg.items()}
    for path in NOT_RESULT_KEYS:
        node = out
        for key in path[:-1]:
            node = node.get(key, {})
        node.pop(path[-1], None)
    return out


def scene_hash(cfg: dict) -> str:
    """Content hash of a resolved scene (defaults filled): the identity of a run.

    The keys of NOT_RESULT_KEYS are left out (thread count, checkpoint interval, skin). What
    the engine derives from the scene (β or F_y from the restitution target, the automatic dt)
    follows from it and from the physics code, whose own fingerprint is recorded beside it.
    """
    canonical = json.dumps(_numbers_as_floats(result_scene(cfg)),
                           sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()[:12]


def _numbers_as_floats(node):
    """60 and 60.0 are one angle: every number hashes as a float (repr round-trips exactly)."""
    if isinstance(node, dict):
        return {str(k): _numbers_as_floats(v) for k, v in node.items()}
    if isinstance(node, (list, tuple)):
        return [_numbers_as_floats(v) for v in node]
    if isinstance(node, bool) or node is None or isinstance(node, str):
        return node
    return float(node)
