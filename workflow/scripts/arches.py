import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import pandas as pd

    from hopper_sim.analysis.arches import arch_tables, rrw_table

    arches, releases = arch_tables(list(snakemake.input.runs))
    arches.to_csv(snakemake.output.arches, index=False)
    releases.to_csv(snakemake.output.releases, index=False)
    print(f"{len(arches)} jams, {int((arches['size'] > 0).sum())} with an arch; {len(releases)} releases")
    if "walk" in snakemake.output.keys():
        walk = rrw_table(pd.read_csv(snakemake.input.jam_probability), arches)
        walk.to_csv(snakemake.output.walk, index=False)
        print(walk.to_string(index=False))
