import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import pandas as pd

    from hopper_sim.analysis.campaign_fits import beverloo_table

    beverloo_table(pd.read_csv(snakemake.input.runs)).to_csv(snakemake.output[0], index=False)
