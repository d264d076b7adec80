import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import json

    import pandas as pd

    from hopper_sim.analysis.campaign_fits import survival_tables

    curve, tau, law = survival_tables(pd.read_csv(snakemake.input.intervals),
                                      pd.read_csv(snakemake.input.runs),
                                      pd.read_csv(snakemake.input.beverloo),
                                      json.loads(snakemake.params.studies))
    curve.to_csv(snakemake.output.curve, index=False)
    tau.to_csv(snakemake.output.tau, index=False)
    law.to_csv(snakemake.output.law, index=False)
