import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    from hopper_sim import figures

    draw = getattr(figures, snakemake.params.figure)
    draw([snakemake.output.png, snakemake.output.pdf], **dict(snakemake.input.items()))
