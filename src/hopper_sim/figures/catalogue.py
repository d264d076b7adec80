"""Every figure the workflow draws, in one list: the workflow generates one rule per entry
(``workflow/rules/figures.smk``) and the tests check the list against the drawing functions
and the captions.

An input's source is a table (``tables/<name>.csv`` of the preset), or ``snapshot_run`` (the
run file of the preset's snapshot case) or ``run_files`` (every grid run file).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Figure:
    name: str      # figures/<name>.png and .pdf, and the rule figure_<name>
    draw: str      # the function of hopper_sim.figures: draw(outputs, **inputs)
    inputs: tuple  # (argument, source) pairs
    caption: str   # workflow/report/<caption>.rst
    category: str  # the HTML report's section
    study: str = "grid"  # drawn when the preset has this study: grid, jamming, release_study, model_study
                         # or calibration


FIGURES = (
    Figure("snapshot", "snapshot", (("run", "snapshot_run"),), "snapshot", "Configuration snapshot"),
    Figure("empty_time", "empty_time", (("runs", "runs"),), "empty_time", "Empty time"),
    Figure("beverloo", "beverloo", (("runs", "runs"), ("fit", "beverloo")), "beverloo", "Beverloo"),
    Figure("survival", "survival", (("curve", "survival"), ("tau", "tau")), "survival", "Survival"),
    Figure("tau", "tau", (("tau", "tau"), ("law", "tau_law"), ("laws", "flow_laws")), "tau", "Survival"),
    Figure("mean_avalanche", "mean_avalanche", (("tau", "tau"), ("laws", "flow_laws")),
           "mean_avalanche", "Survival"),
    Figure("avalanche_sizes", "avalanche_sizes", (("curve", "avalanche_sizes"), ("tail", "avalanche_tail")),
           "avalanche_sizes", "Survival"),
    Figure("force_chains", "force_chains", (("runs", "run_files"),), "force_chains", "Force chains"),
    Figure("photoelastic", "photoelastic_still", (("runs", "run_files"),), "photoelastic", "Force chains"),
    Figure("arches", "arches", (("arches", "arches"), ("releases", "arch_releases")), "arches", "Arches"),
    Figure("velocity_field", "flow_field", (("run", "snapshot_run"),), "velocity_field", "Velocity field"),
    Figure("jam_probability", "jam_probability", (("table", "jam_probability"),), "jam_probability",
           "Jamming", "jamming"),
    Figure("jamming_tau", "jamming_tau", (("tau", "jamming_tau"), ("law", "jamming_tau_law"),
                                          ("laws", "jamming_flow_laws")), "jamming_tau", "Jamming", "jamming"),
    Figure("jamming_mean_avalanche", "mean_avalanche", (("tau", "jamming_tau"), ("laws", "jamming_flow_laws")),
           "mean_avalanche", "Jamming", "jamming"),
    Figure("jamming_arches", "jamming_arches", (("arches", "jamming_arches"), ("walk", "jamming_arch_walk"),
                                                ("releases", "jamming_arch_releases")),
           "jamming_arches", "Jamming", "jamming"),
    Figure("release_study", "release_study", (("runs", "release_study_runs"), ("summary", "release_study")),
           "release_study", "Jamming", "release_study"),
    Figure("model_study", "model_study", (("summary", "model_study"),), "model_study", "Sub-model study",
           "model_study"),
    Figure("calibration", "calibration", (("points", "calibration_points"), ("fidelity", "calibration_fidelity")),
           "calibration", "Calibration", "calibration"),
    Figure("calibration_rounds", "calibration_rounds", (("observations", "calibration_observations"),
                                                        ("parameters", "calibration"), ("points", "calibration_points")),
           "calibration_rounds", "Calibration", "calibration"),
)


def figures_of(studies) -> list[Figure]:
    """The figures of a preset that has the given studies ("grid" always)."""
    return [f for f in FIGURES if f.study == "grid" or f.study in studies]
