"""Slow, deterministic numbers kept on disk between processes: a restitution fit, a disk's
line-contact time.

Every run of a campaign is its own process, and each used to fit its law's free coefficient to
the restitution target (ten head-on impacts integrated to 1e-11) and, for disks, integrate the
line contact's time for the automatic step: about 0.2 s of work and, for the scipy modules they
need, 0.5-0.7 s of imports, in a job of a few seconds (the jamming study's 250 disks). A stored
value is the very float the function returned for the same arguments, under a key of the code
that computes it and of the numerical libraries' versions: a hit gives the result a fresh
computation would, bit for bit, and an edit of that code or an upgrade computes afresh. The
files sit beside the compiled kernels (``compiled_cache``), one per call, each written whole
and renamed into place, so processes running at once never read half a file; where nothing is
writable the function is simply called.

Written by hand: joblib.Memory does this, but importing joblib costs about 0.4 s, most of
what a hit saves.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import tempfile
from importlib import metadata
from pathlib import Path

from .fingerprint import code_fingerprint

# The code a stored value depends on: the laws and the fit (contact), the closed forms and the
# quadrature (materials), the defaults they read (thesis and its data, errors), and this file.
MEMO_CODE = ("contact", "materials.py", "thesis.py", "data", "errors.py", "memo.py")
LIBRARIES = ("numpy", "scipy", "numba")

_directory: Path | None = None


def memo_dir() -> Path:
    """This code's directory of stored values, beside its compiled kernels."""
    global _directory
    if _directory is None:
        from .compiled_cache import use_keyed_cache

        versions = ",".join(f"{lib}={metadata.version(lib)}" for lib in LIBRARIES)
        key = hashlib.sha256(f"{code_fingerprint(*MEMO_CODE)};{versions}".encode()).hexdigest()[:16]
        _directory = Path(use_keyed_cache()).parent / f"memo-{key}"
    return _directory


def _read(path: Path, call: str):
    try:
        stored = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(stored, dict) or stored.get("call") != call:
        return None  # another call under the same short hash: computed afresh
    value = stored.get("value")
    return value if isinstance(value, float) else None


def _write(path: Path, call: str, value: float) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            json.dump({"call": call, "value": value}, fh)  # floats as repr: exact
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only place: the value is computed again next time


def stored(fn):
    """Keep ``fn``'s float results on disk, keyed by its arguments' reprs (floats repr exactly;
    a dataclass argument reprs its every field)."""
    name = f"{fn.__module__}.{fn.__qualname__}"

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        call = f"{name}{args!r}{sorted(kwargs.items())!r}"
        path = memo_dir() / f"{fn.__name__}-{hashlib.sha256(call.encode()).hexdigest()[:24]}.json"
        value = _read(path, call)
        if value is None:
            value = fn(*args, **kwargs)
            if isinstance(value, float) and math.isfinite(value):
                _write(path, call, value)
        return value

    wrapper.uncached = fn
    return wrapper
