"""One function per picture of docs/analyses.md#figures. Each takes ([png, pdf], **inputs by name) and writes both
files; ``catalogue.FIGURES`` lists which inputs each is drawn from."""

from .arches import arches, jamming_arches, photoelastic_still
from .calibration import calibration, calibration_rounds
from .flow_field import flow_field
from .model_study import model_study
from .pictures import (avalanche_sizes, beverloo, empty_time, force_chains, jam_probability, jamming_tau,
                       mean_avalanche, release_study, snapshot, survival, tau, work_precision)

__all__ = ["snapshot", "empty_time", "beverloo", "survival", "tau", "mean_avalanche", "avalanche_sizes",
           "jam_probability", "jamming_tau", "release_study", "force_chains", "flow_field", "work_precision",
           "calibration", "arches", "jamming_arches", "photoelastic_still",
           "calibration_rounds", "model_study"]
