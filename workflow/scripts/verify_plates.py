"""verify_plates: the plates case's runs as one table, and their summary per time step."""
import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import json

    import pandas as pd

    from hopper_sim import verification

    runs = pd.DataFrame([json.load(open(f)) for f in snakemake.input])
    runs.to_csv(snakemake.output.runs, index=False)
    verification.plate_dt_summary(runs).to_csv(snakemake.output.summary, index=False)
