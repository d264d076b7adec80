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
include: "workflow/rules/calibrate.smk"


rule all:
    input:
        all_outputs(),
    default_target: True
