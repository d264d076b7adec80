import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import pandas as pd

    from hopper_sim.analysis.avalanches import avalanche_tables

    curve, tail = avalanche_tables(pd.read_csv(snakemake.input.intervals))
    curve.to_csv(snakemake.output.curve, index=False)
    tail.to_csv(snakemake.output.tail, index=False)
