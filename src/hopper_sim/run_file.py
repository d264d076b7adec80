"""From a resolved scene to its run file: checkpointed, resumable, written atomically.

The frames and checkpoints of a run live in ``OUT.checkpoint/`` while it goes; the folder is
removed once the run file is complete. Used by ``hopper-sim run`` and the workflow's simulate rule.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from .io.netcdf import write_run
from .scene.discharge import run_discharge


def checkpoint_dir(out) -> Path:
    return Path(f"{out}.checkpoint")


def simulate_to_file(cfg, out, resume=False, progress=None, check=None):
    """Run one discharge into ``out``; with ``resume``, continue from its checkpoint if any.

    Without ``resume`` a checkpoint left by an earlier attempt is discarded first. ``check``
    (ds, path) is applied to the written file before it is renamed into place.
    """
    work = checkpoint_dir(out)
    if not resume and work.exists():
        shutil.rmtree(work)
    rec = run_discharge(cfg, progress, workdir=work, resume=resume)
    write_run(rec, out, check=check)
    rec.frames.remove()
    shutil.rmtree(work, ignore_errors=True)
    return rec
