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


def kernel_variant(scene: dict) -> str:
    """The compiled version of the kernel a resolved scene runs on: its shape, its normal law,
    and the optional sub-models it uses ("sphere+plastic", "disk+elastic+rolling",
    "sphere+restitution+constant-kt+plates", ...). Every integrator and parameter value shares
    one version (they are numbers the kernel reads); the laws and sub-models are compiled in."""
    from .contact.units import ContactModel
    from .engine.simulation import sub_models

    shape, material, plates = scene["particles"]["shape"], scene["material"], scene["plates"]
    contact = ContactModel(model=material["model"], tangential=material["tangential"],
                           rolling=scene["rolling"]["model"], plate_friction=plates["friction"],
                           plate_load=plates["load"], plate_wedge=plates["wedge"])
    return variant_name(*sub_models(shape, contact))


def variant_name(disks, rolling, plates, plastic, restitution, constant_kt) -> str:
    """The name of the kernel version with these laws and optional sub-models compiled in."""
    law = "plastic" if plastic else "restitution" if restitution else "elastic"
    return "+".join(["disk" if disks else "sphere", law] + ["constant-kt"] * constant_kt
                    + ["rolling"] * rolling + ["plates"] * plates)


def warm_kernels(scene: dict) -> float:
    """Compile (or load) the kernels a resolved scene uses, by running a miniature of it (at
    most 60 of its particles, settled loosely, 0.02 s of discharge, no files), while holding a
    lock on its kernel version; returns the wall time. A campaign's run calls it first: of runs
    that start at once only one compiles a version, the others wait for it and then load it,
    where each would otherwise compile the same code (about 50 s, and on a cluster as often as
    runs start together). With the kernels cached it costs what loading them would cost the
    run itself, about half a second."""
    import fcntl
    import time

    from .scene import config as scene_config
    from .scene.discharge import run_discharge

    started = time.perf_counter()
    count = min(int(scene["particles"]["count"]), 60)
    # settled loosely: only the code paths matter, not the bed
    mini = scene_config.resolve(scene, [f"particles.count={count}", "time.max_time=0.02",
                                        "fill.kinetic_energy=1e-3", "output.frames_per_second=0",
                                        "output.force_times=[0.01]", "output.forces_at_jams=0"])
    lock = Path(use_keyed_cache()) / f"{kernel_variant(scene)}.lock"
    lock.parent.mkdir(parents=True, exist_ok=True)
    with open(lock, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)  # released when the file closes
        run_discharge(mini, progress=False)
    return time.perf_counter() - started
