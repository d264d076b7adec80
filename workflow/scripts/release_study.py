import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import pandas as pd

    from hopper_sim.analysis.release_study import release_table

    table = release_table(pd.read_csv(snakemake.input.runs), list(snakemake.params.order))
    table.to_csv(snakemake.output[0], index=False)
    print(table.to_string(index=False))
