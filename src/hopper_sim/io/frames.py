"""Frames streamed to disk while a run goes: memory does not grow with the run's length.

One raw float32 file per per-particle field in a spool directory, appended frame by frame and
fsynced at each checkpoint; a resumed run truncates them to the frames its checkpoint counted.
The run file is assembled from them at the end (``netcdf.write_run``), a block of frames at a
time. Raw files rather than netCDF, because an HDF5 file killed mid-write may be unreadable.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import weakref
from pathlib import Path

import numpy as np

# field name -> per-particle shape
FIELDS = {"pos": (2,), "vel": (2,), "omega": ()}


class FrameSpool:
    """Append-only frames of n particles (float32, NaN for particles that have left)."""

    def __init__(self, n, directory=None, count=0):
        self.n = int(n)
        self.count = int(count)
        if directory is None:
            directory = tempfile.mkdtemp(prefix="hopper_sim_frames_")
            weakref.finalize(self, shutil.rmtree, directory, True)
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self._fh = {}
        for name, shape in FIELDS.items():
            path = self.dir / f"{name}.f32"
            fh = open(path, "r+b" if path.exists() else "w+b")
            fh.truncate(self.count * self._frame_bytes(shape))  # drop frames after the checkpoint
            fh.seek(0, os.SEEK_END)
            self._fh[name] = fh

    def _frame_bytes(self, shape):
        return self.n * int(np.prod(shape, dtype=np.int64)) * 4

    def append(self, **fields):
        for name, shape in FIELDS.items():
            a = np.ascontiguousarray(fields[name], np.float32).reshape((self.n,) + shape)
            self._fh[name].write(a.tobytes())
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
