import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    from hopper_sim.calibration_rounds import write_round

    write_round(dict(snakemake.config), int(snakemake.wildcards.round), list(snakemake.input.previous),
                snakemake.output.proposal)
