"""Where a command writes: an ``--out`` that can be written and is none of the command's inputs,
and a lock that keeps a second writer of the same output away while the first runs.

``check_out`` refuses, before anything is computed, an ``--out`` that is a directory, lies in a
folder that cannot be written or created, or is one of the command's inputs (the same path after
resolving links, or the same file by device and inode): ``hopper-sim run s.yaml --out s.yaml``
would replace its scene, ``hopper-sim movie r.nc --out r.nc`` its run file.

``hold(out)`` takes an exclusive ``fcntl`` lock on ``OUT.lock`` beside the output for as long as
the run writes it and its checkpoint folder; a second writer is refused at once, naming the PID
that holds it. The lock dies with its process, so a crashed run never blocks the next one (its
lock file, if left behind, is taken over).

``disk_full`` words a write that failed for want of space (``is_disk_full``): what, where, and
how much is free.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import shutil
import tempfile
from pathlib import Path

from .errors import ParameterError


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.resolve() == b.resolve():
            return True
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_out(out, inputs=(), option="--out"):
    """Refuse an ``option`` that cannot be written, before anything is computed: a directory, a
    path whose folder neither exists as a writable directory nor can be created, or one of the
    command's ``inputs``."""
    path = Path(out)
    for given in inputs:
        if _same_file(path, Path(given)):
            raise ParameterError(f"{option} = {str(out)!r} is the input {given} of the same command; "
                                 f"allowed: a path that is none of its inputs (it would be replaced)")
    if path.is_dir():
        raise ParameterError(f"{option} = {str(out)!r} is a directory; allowed: a file path")
    folder = path.absolute().parent
    existing = folder
    while not existing.exists():  # the folder will be created: its nearest existing ancestor
        existing = existing.parent
    if not existing.is_dir():
        raise ParameterError(f"{option} = {str(out)!r}: its folder cannot be created, {existing} is not a "
                             f"directory; allowed: a path in a writable directory")
    try:  # a real write, not os.access: it also sees read-only file systems and root's rights
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as exc:
        what = "written to" if existing == folder else "created"
        raise ParameterError(f"{option} = {str(out)!r}: the folder {folder} cannot be {what} "
                             f"({exc.strerror or exc}); allowed: a path in a writable directory") from None
    return path  # an old file there, even read-only, is replaced by the final rename


def lock_path(out) -> Path:
    return Path(f"{out}.lock")


@contextlib.contextmanager
def hold(out):
    """Hold the exclusive lock of output ``out`` (``OUT.lock``, holding the PID) for the block;
    ParameterError at once if another process holds it."""
    path = lock_path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise ParameterError(f"--out = {str(out)!r} is being written by another run (PID {pid}, "
                                 f"lock {path}); allowed: an output no other run is writing") from None
        # The holder before us may have removed the file between our open and our lock: then
        # the lock is on a file nobody else sees, and we start again.
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        path.unlink(missing_ok=True)  # while still locked: a waiting writer then starts again
        os.close(fd)


LOW_SPACE = 4 << 20  # bytes: less free than this after a failed write is a full disk


def is_disk_full(exc, folder) -> bool:
    """A write that failed for want of space: ENOSPC or EDQUOT, or an HDF error (how netCDF4
    reports a failed write) with almost nothing left free in ``folder``."""
    if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return True
    if isinstance(exc, (OSError, RuntimeError)) and "HDF error" in str(exc):
        try:
            return shutil.disk_usage(folder).free < LOW_SPACE
        except OSError:
            return False
    return False


def _size(nbytes) -> str:
    for unit in ("bytes", "kB", "MB", "GB"):
        if nbytes < 1000 or unit == "GB":
            return f"{nbytes:.0f} {unit}" if unit == "bytes" else f"{nbytes:.1f} {unit}"
        nbytes /= 1000


def disk_full(folder, what, written=None) -> str:
    """The words of a full disk: what could not be written, where, and how much is free."""
    try:
        free = _size(shutil.disk_usage(folder).free)
    except OSError:
        free = "unknown"
    done = f", {_size(written)} of it written when it stopped" if written else ""
    return f"no space left on the device to write {what} ({free} free in {folder}{done})"
