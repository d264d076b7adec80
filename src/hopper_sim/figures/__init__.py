"""One function per picture of SPEC 5. Each takes (inputs, [png, pdf]) and writes both files."""

from .pictures import (avalanche_sizes, beverloo, empty_time, force_chains, jam_probability, jamming_tau,
                       mean_avalanche, release_study, snapshot, survival, tau, velocity_field,
                       work_precision)
from .calibration import calibration

__all__ = ["snapshot", "empty_time", "beverloo", "survival", "tau", "mean_avalanche", "avalanche_sizes",
           "jam_probability", "jamming_tau", "release_study", "force_chains", "velocity_field", "work_precision",
           "calibration"]
