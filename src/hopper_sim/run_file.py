"""From a resolved scene to its run file: checkpointed, resumable, written atomically.

The frames and checkpoints of a run live in ``OUT.checkpoint/`` while it goes; the folder is
removed once the run file is complete. One run at a time writes an output: it holds the lock
``OUT.lock`` (``outputs.hold``) from before it touches the checkpoint folder until the file is
in place, so a second run of the same ``--out`` is refused at once instead of deleting the first
one's checkpoint. A full disk while the checkpoint folder or the run file is written is one
ParameterError line; the previous run file and checkpoint are left as they were. Used by
``hopper-sim run`` and the workflow's simulate rule.
"""

from __future__ import annotations

import errno
import shutil
from pathlib import Path

from .errors import ParameterError
from .io.netcdf import write_run
from .outputs import disk_full, hold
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
