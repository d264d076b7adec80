import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import pandas as pd

    from hopper_sim.analysis.campaign_fits import flow_law_table

    laws = flow_law_table(pd.read_csv(snakemake.input.intervals), pd.read_csv(snakemake.input.runs),
                          pd.read_csv(snakemake.input.beverloo))
    laws.to_csv(snakemake.output[0], index=False)
    print(f"{laws.note.eq('').sum()} law fits, {laws.note.ne('').sum()} not possible")
