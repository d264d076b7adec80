"""From a resolved scene to its run file: checkpointed, resumable, written atomically.

The frames and checkpoints of a run live in ``OUT.checkpoint/`` while it goes; the folder is
removed once the run file is complete. One run at a time writes an output: it holds the lock
``OUT.lock`` (``outputs.hold``) from before it touches the checkpoint folder until the file is
in place, so a second run of the same ``--out`` is refused at once instead of deleting the first
one's checkpoint. A full disk while the checkpoint folder or the run file is written is one
ParameterError line; the previous run file and checkpoint are left as they were. Used by
``hopper-sim run`` and the workflow's simulate rule, which first warms the kernels its scene
runs on (``warm_kernels``: one run at a time compiles a kernel version, the others load it).
"""

from __future__ import annotations

import errno
import fcntl
import shutil
import time
from pathlib import Path

from .compiled_cache import use_keyed_cache
from .contact.units import ContactModel
from .engine.simulation import sub_models
from .errors import ParameterError
from .io.netcdf import write_run
from .outputs import disk_full, hold
from .scene import config as scene_config
from .scene.discharge import run_discharge


def checkpoint_dir(out) -> Path:
    return Path(f"{out}.checkpoint")


def simulate_to_file(cfg, out, resume=False, progress=None, check=None):
    """Run one discharge into ``out``; with ``resume``, continue from its checkpoint if any.

    Without ``resume`` a checkpoint left by an earlier attempt is discarded first. ``check``
    (ds, path) is applied to the written file before it is renamed into place.
    """
    work = checkpoint_dir(out)
    with hold(out):
        if not resume and work.exists():
            shutil.rmtree(work)
        try:
            rec = run_discharge(cfg, progress, workdir=work, resume=resume)
        except OSError as exc:
            if exc.errno not in (errno.ENOSPC, errno.EDQUOT):
                raise
            raise ParameterError(f"{work}: {disk_full(work, 'the checkpoint folder')}; the last "
                                 f"checkpoint there is kept: free some space and run the same "
                                 f"command again (with --resume) to continue from it") from None
        try:
            write_run(rec, out, check=check)
        except ParameterError as exc:
            raise ParameterError(f"{exc}; the checkpoint folder {work} is kept: free some space "
                                 f"and run the same command again (with --resume)") from None
        rec.frames.remove()
        shutil.rmtree(work, ignore_errors=True)
    return rec


def kernel_variant(scene: dict) -> str:
    """The compiled version of the kernel a resolved scene runs on: its shape, its normal law,
    and the optional sub-models it uses ("sphere+plastic", "disk+elastic+rolling",
    "sphere+restitution+constant-kt+plates", ...). Every integrator and parameter value shares
    one version (they are numbers the kernel reads); the laws and sub-models are compiled in."""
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
