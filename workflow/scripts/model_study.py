import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import json

    import pandas as pd

    from hopper_sim.analysis.model_study import model_study_table

    table = model_study_table(pd.read_csv(snakemake.input.runs), pd.DataFrame(json.loads(snakemake.params.listing)),
                              snakemake.params.observable)
    table.to_csv(snakemake.output[0], index=False)
    print(table.to_string(index=False))
