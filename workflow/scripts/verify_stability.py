"""verify_stability: the stability cases as one table."""
import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import json

    import pandas as pd

    pd.DataFrame([json.load(open(f)) for f in snakemake.input]).to_csv(snakemake.output[0], index=False)
