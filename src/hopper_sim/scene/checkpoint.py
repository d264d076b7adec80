"""Checkpoints of a discharge: the complete state, so that a resumed run is bit-identical.

A checkpoint holds the engine's state (positions, velocities, spins, forces, every contact's
history and the neighbour lists it lives in, the rebuild reference, the particles' numbering
by place: ``Engine.ids``), the run's record so far
(exits, jams, kicks, snapshots, the flow monitor), the loop's own state (next frame, pending
force snapshots, the kick RNG) and the sha256 of the frames already streamed. It is taken
between two checks, written to a temporary file and renamed, so a kill at any moment leaves the
previous one intact.

The file is data, never code: an ``.npz`` of plain arrays (read with ``allow_pickle=False``)
beside a JSON header for everything else (numbers, strings, and lists, tuples, dicts and the
registered dataclasses made of them: ``register``), and a sha256 over both. A checkpoint whose
file does not open, does not match its checksum or does not fit the engine is
``CorruptCheckpoint``: the run sets it aside (``set_aside``) and starts afresh. A pickle left by
an older version (or planted) is never opened.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..fingerprint import LOADED_PHYSICS_CODE, result_scene
from ..io.run_checks import flatten_keys

CHECKPOINT_FILE = "checkpoint.npz"
LEGACY_FILES = ("checkpoint.pkl",)  # pickles of format 1: never read
FORMAT = 2
_MISSING = object()
# Engine attributes that decide the future of a run (scratch buffers are not among them).
ENGINE_ARRAYS = ("pos", "vel", "omega", "force", "torque", "alive", "pos_ref", "half_skin", "prm", "plate_xi",
                 "ids")
ENGINE_SCALARS = ("t", "step", "rebuilds", "_sorted_at", "max_overlap_seen", "max_overlap_particle",
                  "max_overlap_time", "max_overlap_position", "deep_contacts_max",
                  "deep_contacts", "skin", "_forces_valid", "_resume",
                  "time_kernel", "time_rebuild", "forced_rebuilds")  # timers go on after a resume
VARIABLE_LENGTH = ("alive",)  # shrinks as particles leave


def engine_state(eng) -> dict:
    state = {k: getattr(eng, k).copy() for k in ENGINE_ARRAYS}
    state.update({k: getattr(eng, k) for k in ENGINE_SCALARS})
    state["nb"] = tuple(a.copy() for a in eng.nb)
    state["wn"] = tuple(a.copy() for a in eng.wn)
    state["walls_active"] = eng.walls.active.copy()
    return state


def restore_engine(eng, state):
    """Put a saved state into ``eng``; CorruptCheckpoint, before anything changes, if an array
    is missing, of another type or rank than the engine's own, or of another length (the list
    of particles still there, and the lists' buffers, may have another)."""
    for k in ("nb", "wn"):
        if not isinstance(state.get(k), tuple) or len(state[k]) != len(getattr(eng, k)):
            raise CorruptCheckpoint(f"its engine state has no {k} lists of the engine's kind")
    arrays = [(k, getattr(eng, k), state.get(k)) for k in ENGINE_ARRAYS]
    arrays.append(("walls_active", eng.walls.active, state.get("walls_active")))
    arrays += [(f"{k}[{i}]", a, b) for k in ("nb", "wn") for i, (a, b) in
               enumerate(zip(getattr(eng, k), state[k]))]
    for k, current, saved in arrays:
        fixed = k not in VARIABLE_LENGTH and "[" not in k
        if (not isinstance(saved, np.ndarray) or saved.dtype != current.dtype
                or saved.ndim != current.ndim or (fixed and saved.shape != current.shape)):
            what = (f"{saved.dtype} {saved.shape}" if isinstance(saved, np.ndarray)
                    else type(saved).__name__)
            raise CorruptCheckpoint(f"its engine array {k} is {what}, the engine's "
                                    f"{current.dtype} {current.shape}")
    alive = state["alive"]
    if alive.size and (alive.min() < 0 or alive.max() >= eng.n):
        raise CorruptCheckpoint(f"its engine array alive names particles outside 0 to {eng.n - 1}")
    missing = [k for k in ENGINE_SCALARS if k not in state]
    if missing:
        raise CorruptCheckpoint(f"its engine state lacks {', '.join(missing)}")
    if not np.array_equal(np.sort(state["ids"]), np.arange(eng.n)):
        raise CorruptCheckpoint(f"its engine array ids is not a numbering of the particles 0 to {eng.n - 1}")
    # the particles into the checkpoint's numbering first: the arrays it does not hold (radii,
    # masses) follow their particles, those it holds are overwritten below
    eng.reorder_to(state["ids"])
    for k in ENGINE_ARRAYS:
        current = getattr(eng, k)
        if current.shape == state[k].shape:
            current[...] = state[k]  # in place: the kernel holds no other reference
        else:
            setattr(eng, k, state[k].copy())
    for k in ENGINE_SCALARS:
        setattr(eng, k, state[k])
    eng.nb = tuple(a.copy() for a in state["nb"])
    eng.wn = tuple(a.copy() for a in state["wn"])
    eng.walls.active[:] = state["walls_active"]


class StaleCheckpoint(ParameterError):
    """A checkpoint that cannot continue this run: of another scene, format or physics code."""


class CorruptCheckpoint(StaleCheckpoint):
    """A checkpoint whose content is not what was saved: unreadable, failing its checksum, a
    short or changed frames spool, a pickle. The run sets it aside and starts afresh."""


# Encoding ------------------------------------------------------------------------------------
# JSON objects are only ever these tags, so every other value is a list, a string, a number,
# a bool or null; arrays and numpy scalars go into the .npz, named a0, a1, ...
_CLASSES: dict[str, type] = {}


def register(*classes):
    """Classes whose instances a checkpoint may hold, by their ``__getstate__`` (every field,
    whatever is added later, as long as it is made of plain values) and rebuilt by name: the
    only classes a checkpoint can name."""
    for cls in classes:
        _CLASSES[cls.__name__] = cls


def _encode(obj, arrays):
    if obj is None or isinstance(obj, (bool, str, int)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else {"$float": repr(obj)}
    if isinstance(obj, (np.ndarray, np.generic)):
        a = np.asarray(obj)
        if a.dtype.hasobject:
            raise TypeError("a checkpoint cannot hold an array of Python objects")
        name = f"a{len(arrays)}"
        arrays[name] = a
        return {"$array" if isinstance(obj, np.ndarray) else "$scalar": name}
    if isinstance(obj, list):
        return [_encode(v, arrays) for v in obj]
    if isinstance(obj, tuple):
        return {"$tuple": [_encode(v, arrays) for v in obj]}
    if isinstance(obj, dict):
        return {"$dict": [[_encode(k, arrays), _encode(v, arrays)] for k, v in obj.items()]}
    name = type(obj).__name__
    if _CLASSES.get(name) is type(obj):
        return {"$object": name, "state": _encode(obj.__getstate__(), arrays)}
    raise TypeError(f"a checkpoint cannot hold a {type(obj).__module__}.{name}")


def _decode(node, arrays):
    if isinstance(node, list):
        return [_decode(v, arrays) for v in node]
    if not isinstance(node, dict):
        return node
    (tag, value), *rest = node.items()
    if tag == "$float" and not rest and value in ("nan", "inf", "-inf"):
        return float(value)
    if tag in ("$array", "$scalar") and not rest:
        a = arrays[value]
        return a if tag == "$array" else a[()]
    if tag == "$tuple" and not rest:
        return tuple(_decode(v, arrays) for v in value)
    if tag == "$dict" and not rest:
        return {_hashable(_decode(k, arrays)): _decode(v, arrays) for k, v in value}
    if tag == "$object" and [k for k, _ in rest] == ["state"] and value in _CLASSES:
        cls = _CLASSES[value]
        obj = cls.__new__(cls)
        state = _decode(node["state"], arrays)
        if not isinstance(state, dict):
            raise ValueError(f"the state of a {value} is not a mapping")
        if hasattr(cls, "__setstate__"):
            obj.__setstate__(state)
        else:
            obj.__dict__.update(state)
        return obj
    raise ValueError(f"unknown entry {tag!r}")


def _hashable(key):
    if isinstance(key, (list, dict, np.ndarray)):
        raise ValueError(f"a {type(key).__name__} as a key")
    return key


def _digest(header: bytes, arrays: dict) -> str:
    h = hashlib.sha256(b"hopper_sim checkpoint\n")
    h.update(len(header).to_bytes(8, "little"))
    h.update(header)
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(json.dumps([name, a.dtype.str, a.shape]).encode())
        h.update(a.tobytes())
    return h.hexdigest()


# Files ---------------------------------------------------------------------------------------
def save(directory, state: dict):
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    state = dict(state, format=FORMAT, physics_code=LOADED_PHYSICS_CODE)
    arrays = {}
    header = json.dumps(_encode(state, arrays), allow_nan=False, separators=(",", ":")).encode()
    entries = dict(arrays, header=np.frombuffer(header, np.uint8),
                   digest=np.frombuffer(_digest(header, arrays).encode(), np.uint8))
    fd, tmp = tempfile.mkstemp(prefix=".checkpoint.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **entries)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, directory / CHECKPOINT_FILE)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _read(path) -> dict:
    """The saved state of a checkpoint file, its checksum verified; CorruptCheckpoint if not."""
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:
            entries = {k: z[k] for k in z.files}
    except Exception as exc:  # a damaged zip or .npy fails in many ways; none is a bug here
        raise CorruptCheckpoint(f"checkpoint {path} is unreadable ({type(exc).__name__}: "
                                f"{' '.join(str(exc).split())})") from None
    header, digest = entries.pop("header", None), entries.pop("digest", None)
    if header is None or digest is None or header.dtype != np.uint8 or digest.dtype != np.uint8:
        raise CorruptCheckpoint(f"checkpoint {path} is not a hopper_sim checkpoint (no header "
                                f"or checksum)")
    header = header.tobytes()
    if _digest(header, entries) != digest.tobytes().decode("ascii", "replace"):
        raise CorruptCheckpoint(f"checkpoint {path} does not match its sha256: it was damaged "
                                f"or changed after it was written")
    try:
        state = _decode(json.loads(header), entries)
    except (ValueError, KeyError, TypeError, IndexError, AttributeError, RecursionError) as exc:
        raise CorruptCheckpoint(f"checkpoint {path} does not decode ({exc})") from None
    if not isinstance(state, dict):
        raise CorruptCheckpoint(f"checkpoint {path} does not hold a state")
    return state


def load(directory, cfg) -> dict | None:
    """The checkpoint in ``directory`` for this scene, None if there is none. One that is not
    what was saved is CorruptCheckpoint; one of another scene, format or physics code is
    StaleCheckpoint; each names the file and the reason."""
    directory = Path(directory)
    path = directory / CHECKPOINT_FILE
    if not path.exists():
        legacy = [directory / f for f in LEGACY_FILES if (directory / f).exists()]
        if legacy:
            raise CorruptCheckpoint(f"checkpoint {legacy[0]} is a pickle (an older format, or "
                                    f"put there): never opened, a pickle can run code")
        return None
    state = _read(path)
    if state.get("format") != FORMAT:
        raise StaleCheckpoint(f"checkpoint {path} has format {state.get('format')}, this version "
                              f"reads {FORMAT}; delete it to start afresh")
    if state.get("physics_code") != LOADED_PHYSICS_CODE:
        raise StaleCheckpoint(f"checkpoint {path} was made by other physics code; delete it to "
                              f"start afresh")
    if not isinstance(state.get("cfg"), dict):
        raise CorruptCheckpoint(f"checkpoint {path} holds no scene")
    had, want = flatten_keys(result_scene(state["cfg"])), flatten_keys(result_scene(cfg))
    key = next((k for k in sorted(had.keys() | want.keys())
                if had.get(k, _MISSING) != want.get(k, _MISSING)), None)
    if key is not None:
        raise StaleCheckpoint(f"checkpoint {path} is of another scene ({key} differs); delete it "
                              f"to start afresh")
    return state


def set_aside(directory) -> Path:
    """Rename a checkpoint folder that cannot be used to ``<folder>.corrupt-N`` (the first N
    free), so that nothing is lost and the run can start afresh in a new folder."""
    directory = Path(directory)
    n = 1
    while Path(f"{directory}.corrupt-{n}").exists():
        n += 1
    aside = Path(f"{directory}.corrupt-{n}")
    os.replace(directory, aside)
    return aside
