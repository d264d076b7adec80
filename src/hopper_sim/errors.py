"""The project's two errors and the one range check that produces most ParameterErrors.

Kept apart so that every layer (config, engine, scene, CLI) can raise and catch them without
importing the engine.
"""

from __future__ import annotations

import math

import numpy as np


class SimulationError(RuntimeError):
    """A run that blew up: names the step, the particle and a safe time step."""


class ParameterError(ValueError):
    """A bad parameter: names it, its value and the allowed range."""


class RunStopped(Exception):
    """A run stopped by a signal (SIGTERM: a kill or a cluster's time limit; SIGINT: Ctrl-C) at
    its next check, in its ``phase``: "placement" (nothing to save: a rerun places the fill
    again), "fill" (``t``: s of settling) or "discharge" (``t``: s after the plate's removal),
    after its state was saved to ``checkpoint`` (None if nothing was saved), from which
    ``--resume`` continues bit-identically."""

    def __init__(self, signum, t, checkpoint, phase="discharge"):
        import signal

        self.signum, self.t, self.checkpoint, self.phase = int(signum), float(t), checkpoint, phase
        name = signal.Signals(self.signum).name
        if checkpoint is not None:
            saved = f"its state is saved in {checkpoint}"
        elif phase == "placement":
            saved = "nothing was computed yet, so nothing was saved"
        else:
            saved = "it had no checkpoint folder, so nothing was saved"
        when = {"placement": "while placing the fill",
                "fill": f"at {self.t:.3f} s into the fill"}.get(
            phase, f"at t = {self.t:.3f} s after the plate's removal")
        super().__init__(f"stopped by {name} {when}; {saved}")


def check_range(name, value, lo=None, hi=None, lo_open=True, hi_open=False, allow_inf=False):
    """Raise ParameterError unless lo < value <= hi (openness per flag); None means unbounded.

    NaN is always refused, and so is infinity unless ``allow_inf`` (for an internal value such as
    a rigid wall's modulus or an infinite yield force, never for a user's input); even then it
    must lie on an unbounded side."""
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
    if ok and not math.isfinite(value):  # NaN, or +-inf where not allowed or bounded
        ok = allow_inf and not math.isnan(value) and (hi is None if value > 0 else lo is None)
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if ok and hi is not None:
        ok = value < hi if hi_open else value <= hi
    if not ok:
        left = "(" if lo_open or lo is None else "["
        right = ")" if hi_open or hi is None else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        finite = "a finite number in " if not allow_inf else ""
        raise ParameterError(f"{name} = {value!r} is out of range: allowed {finite}{left}{lo_s}, {hi_s}{right}")
    return value
