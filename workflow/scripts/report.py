import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    from hopper_sim.report import write_report

    write_report(snakemake.output[0], dict(snakemake.params.config), **dict(snakemake.input.items()))
