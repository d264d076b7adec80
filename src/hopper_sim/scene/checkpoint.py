"""Checkpoints of a discharge: the complete state, so that a resumed run is bit-identical.

A checkpoint holds the engine's state (positions, velocities, spins, forces, every contact's
history and the neighbour lists it lives in, the rebuild reference), the run's record so far
(exits, jams, kicks, snapshots, the flow monitor), the loop's own state (next frame, pending
force snapshots, the kick RNG) and the frames already streamed. It is taken between two checks,
written to a temporary file and renamed, so a kill at any moment leaves the previous one intact.

The file is a pickle: it is only ever read back by the run that wrote it, from its own folder.
"""

from __future__ import annotations

import os
import pickle
import tempfile
from pathlib import Path

from ..errors import ParameterError
from ..fingerprint import LOADED_PHYSICS_CODE, result_scene
from ..io.run_checks import flatten_keys

CHECKPOINT_FILE = "checkpoint.pkl"
FORMAT = 1
_MISSING = object()
# Engine attributes that decide the future of a run (scratch buffers are not among them).
ENGINE_ARRAYS = ("pos", "vel", "omega", "force", "torque", "alive", "pos_ref", "half_skin", "prm", "plate_xi")
ENGINE_SCALARS = ("t", "step", "rebuilds", "max_overlap_seen", "max_overlap_particle",
                  "max_overlap_time", "max_overlap_position", "deep_contacts_max",
                  "deep_contacts", "skin", "_forces_valid", "_resume",
                  "time_kernel", "time_rebuild", "forced_rebuilds")  # timers go on after a resume


def engine_state(eng) -> dict:
    state = {k: getattr(eng, k).copy() for k in ENGINE_ARRAYS}
    state.update({k: getattr(eng, k) for k in ENGINE_SCALARS})
    state["nb"] = tuple(a.copy() for a in eng.nb)
    state["wn"] = tuple(a.copy() for a in eng.wn)
    state["walls_active"] = eng.walls.active.copy()
    return state


def restore_engine(eng, state):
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
    """A checkpoint that cannot continue this run: unreadable, or of another scene or code."""


def save(directory, state: dict):
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    state = dict(state, format=FORMAT, physics_code=LOADED_PHYSICS_CODE)
    fd, tmp = tempfile.mkstemp(prefix=".checkpoint.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb") as fh:
            pickle.dump(state, fh, protocol=pickle.HIGHEST_PROTOCOL)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, directory / CHECKPOINT_FILE)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load(directory, cfg) -> dict | None:
    """The checkpoint in ``directory`` for this scene, None if there is none; a checkpoint of
    another scene or of other physics code is refused with the reason."""
    path = Path(directory) / CHECKPOINT_FILE
    if not path.exists():
        return None
    try:
        with open(path, "rb") as fh:
            state = pickle.load(fh)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ValueError) as exc:
        raise StaleCheckpoint(f"checkpoint {path} is unreadable ({exc}); delete it to start afresh")
    if state.get("format") != FORMAT:
        raise StaleCheckpoint(f"checkpoint {path} has format {state.get('format')}, this version "
                              f"reads {FORMAT}; delete it to start afresh")
    if state["physics_code"] != LOADED_PHYSICS_CODE:
        raise StaleCheckpoint(f"checkpoint {path} was made by other physics code; delete it to "
                              f"start afresh")
    had, want = flatten_keys(result_scene(state["cfg"])), flatten_keys(result_scene(cfg))
    key = next((k for k in sorted(had.keys() | want.keys())
                if had.get(k, _MISSING) != want.get(k, _MISSING)), None)
    if key is not None:
        raise StaleCheckpoint(f"checkpoint {path} is of another scene ({key} differs); delete it "
                              f"to start afresh")
    return state
