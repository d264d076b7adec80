"""One function per picture of SPEC 5. Each takes (inputs, [png, pdf]) and writes both files."""

from .pictures import (beverloo, empty_time, force_chains, snapshot, survival, tau, velocity_field,
                       work_precision)

__all__ = ["snapshot", "empty_time", "beverloo", "survival", "tau", "force_chains", "velocity_field",
           "work_precision"]
