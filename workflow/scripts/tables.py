import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import json

    from hopper_sim.analysis.tables import tables

    runs, intervals = tables(snakemake.input, scenes=json.loads(snakemake.params.scenes))
    runs.to_csv(snakemake.output.runs, index=False)
    intervals.to_csv(snakemake.output.intervals, index=False)
    print(f"{len(runs)} runs, {len(intervals)} flow intervals")
