# hopper_sim campaign: snakemake -j2 regenerates every run, table, figure and the report.
# The preset is config/config.yaml (quick); the full study: --configfile config/thesis.yaml.
from snakemake.utils import min_version

min_version("9.0")


# The default preset, unless a preset is given with --configfile (which would otherwise only be
# merged into it, leaving the default's keys behind).
if not config:

    configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/analyse.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/verify.smk"
include: "workflow/rules/jamming.smk"
include: "workflow/rules/release_study.smk"
include: "workflow/rules/full_size.smk"
include: "workflow/rules/model_study.smk"
include: "workflow/rules/calibrate.smk"


# On a cluster (profiles/slurm) only simulations are cluster jobs: simulate, and the verify
# stage's integrations (verify_collisions, verify_discharge_run, verify_plate_run,
# verify_stability_case). Every other rule (tables, fits, figures, reports, targets) reads a few
# files and takes seconds, so it runs where snakemake runs rather than waiting in the queue. tests/test_slurm.py fails on a rule
# that is neither listed here nor one of its simulations.
localrules:
    all,
    tables,
    beverloo,
    survival,
    flow_laws,
    avalanches,
    figure_snapshot,
    movie_snapshot,
    thesis_cost,
    figure_empty_time,
    figure_beverloo,
    figure_survival,
    figure_tau,
    figure_mean_avalanche,
    figure_avalanche_sizes,
    figure_force_chains,
    arch_tables,
    figure_arches,
    figure_photoelastic,
    figure_velocity_field,
    report,
    reference,
    model_study,
    model_study_tables,
    model_study_summary,
    verify,
    verify_discharge,
    verify_plates,
    verify_stability,
    verify_report,
    jamming,
    jamming_tables,
    jam_probability,
    jamming_beverloo,
    jamming_survival,
    jamming_flow_laws,
    figure_jamming_tau,
    figure_jamming_mean_avalanche,
    figure_jam_probability,
    jamming_arch_tables,
    figure_jamming_arches,
    release_study,
    release_study_tables,
    release_study_summary,
    figure_release_study,
    figure_model_study,
    full_size,
    full_size_tables,
    calibrate,
    calibration_tables,
    calibration_fit,
    calibration_round,
    calibrated_config,
    figure_calibration,
    figure_calibration_rounds,


rule all:
    input:
        all_outputs(),
    default_target: True
