"""Where numba keeps the compiled kernels: a directory keyed by the compiled code itself.

Numba checks a cached function against its own source file only. The kernel inlines the
contact laws from other files, so after an edit of ``contact/laws.py`` (a pull, a checkout) the
cached kernel would still run the old law, while the campaign, whose physics fingerprint did
change, reruns and labels the runs as the new code's. Keying the cache directory by the hash of
every file that holds compiled code (``engine`` and ``contact``: nothing else is jitted or read
by jitted code) makes a changed file mean a fresh compile. A user's NUMBA_CACHE_DIR stays the
root of the keyed directories; otherwise they sit in the package's ``__pycache__``, or the
user's cache directory where the package is read-only. Old keys are left in place: switching
back to a commit finds its kernels compiled.
"""

from __future__ import annotations

import os
from pathlib import Path

from .fingerprint import COMPILED, code_fingerprint

_chosen: str | None = None


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(path, os.W_OK)


def keyed_cache_dir(root: str | None = None) -> str:
    """The cache directory for this checkout's compiled code under ``root`` (none given: the
    package's ``__pycache__``, else the user's cache)."""
    key = f"numba-{code_fingerprint(*COMPILED)}"
    if root:
        return str(Path(root) / key)
    package_cache = Path(__file__).resolve().parent / "__pycache__" / "compiled"
    if _writable(package_cache):
        return str(package_cache / key)
    user_cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "hopper_sim"
    return str(user_cache / key)


def use_keyed_cache() -> str:
    """Point numba's cache at the keyed directory, once per process, before any jitted function
    of the package is defined (``engine`` and ``contact`` call it from their ``__init__``)."""
    global _chosen
    if _chosen is None:
        from numba.core import config

        # numba's own setting: NUMBA_CACHE_DIR, or what a caller set before importing us
        _chosen = keyed_cache_dir(config.CACHE_DIR or None)
        config.CACHE_DIR = _chosen
    return _chosen

