"""Frames streamed to disk while a run goes: memory does not grow with the run's length.

One raw float32 file per per-particle field in a spool directory, appended frame by frame and
fsynced at each checkpoint; a resumed run truncates them to the frames its checkpoint counted.
Each file's sha256 runs along as frames are appended: a checkpoint records it, and a resumed
spool re-hashes the frames it keeps and refuses to go on (``SpoolMismatch``) where a file is
short or its frames differ from the ones the checkpoint saw.
The run file is assembled from them at the end (``netcdf.write_run``), a block of frames at a
time. Raw files rather than netCDF, because an HDF5 file killed mid-write may be unreadable.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import weakref
from pathlib import Path

import numpy as np

# field name -> per-particle shape
FIELDS = {"pos": (2,), "vel": (2,), "omega": ()}
_BLOCK = 1 << 24  # bytes read at a time when a resumed spool re-hashes its frames


class SpoolMismatch(ValueError):
    """A spool file that does not hold the frames its checkpoint recorded: short, or changed."""


class FrameSpool:
    """Append-only frames of n particles (float32, NaN for particles that have left).

    ``count`` > 0 continues a spool of that many frames (the rest are dropped); with ``sha256``
    ({field: hex digest}, as ``digests`` gave at the checkpoint) those frames must hash to it."""

    def __init__(self, n, directory=None, count=0, sha256=None):
        self.n = int(n)
        self.count = int(count)
        if directory is None:
            directory = tempfile.mkdtemp(prefix="hopper_sim_frames_")
            weakref.finalize(self, shutil.rmtree, directory, True)
        self.dir = Path(directory)
        if self.count and not self.dir.is_dir():
            raise SpoolMismatch(f"{self.dir} is missing: its checkpoint counted {self.count} frames")
        self.dir.mkdir(parents=True, exist_ok=True)
        self._fh, self._hash = {}, {}
        try:
            for name, shape in FIELDS.items():
                self._open(name, shape, None if sha256 is None else sha256.get(name, ""))
        except BaseException:
            self.close()
            raise

    def _open(self, name, shape, expected):
        path = self.dir / f"{name}.f32"
        keep = self.count * self._frame_bytes(shape)
        if keep and not path.exists():
            raise SpoolMismatch(f"{path} is missing: its checkpoint counted {self.count} frames")
        fh = open(path, "r+b" if path.exists() else "w+b")
        self._fh[name] = fh
        size = os.fstat(fh.fileno()).st_size
        if size < keep:  # truncate() would pad it with zeros: frames at (0, 0)
            raise SpoolMismatch(f"{path} holds {size} bytes, fewer than the {self.count} frames "
                                f"({keep} bytes) its checkpoint counted")
        fh.truncate(keep)  # drop frames after the checkpoint
        h = self._hash[name] = hashlib.sha256()
        fh.seek(0)
        while fh.tell() < keep:
            h.update(fh.read(min(_BLOCK, keep - fh.tell())))
        if expected is not None and h.hexdigest() != expected:
            raise SpoolMismatch(f"{path}: its {self.count} frames do not match the checkpoint's "
                                f"sha256")
        fh.seek(0, os.SEEK_END)

    def digests(self) -> dict:
        """{field: sha256 hex digest} of the frames appended so far."""
        return {name: h.hexdigest() for name, h in self._hash.items()}

    def _frame_bytes(self, shape):
        return self.n * int(np.prod(shape, dtype=np.int64)) * 4

    def append(self, **fields):
        for name, shape in FIELDS.items():
            data = np.ascontiguousarray(fields[name], np.float32).reshape((self.n,) + shape).tobytes()
            self._fh[name].write(data)
            self._hash[name].update(data)
        self.count += 1

    def flush(self):
        """Everything appended so far is on disk (called before a checkpoint is written)."""
        for fh in self._fh.values():
            fh.flush()
            os.fsync(fh.fileno())

    def array(self, name):
        """All frames of one field as a read-only (frames, n, ...) array mapped from disk."""
        for fh in self._fh.values():
            fh.flush()
        shape = (self.count, self.n) + FIELDS[name]
        if self.count == 0 or self.n == 0:
            return np.zeros(shape, np.float32)
        return np.memmap(self.dir / f"{name}.f32", np.float32, "r", shape=shape)

    def close(self):
        for fh in self._fh.values():
            fh.close()
        self._fh = {}

    def remove(self):
        self.close()
        shutil.rmtree(self.dir, ignore_errors=True)
