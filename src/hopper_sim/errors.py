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


def check_range(name, value, lo=None, hi=None, lo_open=True, hi_open=False):
    """Raise ParameterError unless lo < value <= hi (openness per flag); None means unbounded."""
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
    # NaN fails every comparison below; +inf passes only where there is no upper bound.
    ok = ok and (math.isfinite(value) or (hi is None and value > 0))
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if ok and hi is not None:
        ok = value < hi if hi_open else value <= hi
    if not ok:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise ParameterError(f"{name} = {value!r} is out of range: allowed {left}{lo_s}, {hi_s}{right}")
    return value
