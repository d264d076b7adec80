"""verify_discharge: the discharge runs as one table, and their time-step errors."""
import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import json

    import pandas as pd

    from hopper_sim import verification

    runs = pd.DataFrame([json.load(open(f)) for f in snakemake.input])
    runs.to_csv(snakemake.output.runs, index=False)
    verification.discharge_errors(runs, ("verlet", snakemake.params.reference)).to_csv(
        snakemake.output.errors, index=False)
