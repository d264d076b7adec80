"""verify_stability_case: one stiff or extreme case."""
import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import json

    from hopper_sim import stability

    res = stability.run_case(stability.SLUGS[snakemake.wildcards.case])
    with open(snakemake.output[0], "w") as fh:
        json.dump(res, fh, default=float)
