import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    from hopper_sim.reference_results import keep_reference

    meta = keep_reference(snakemake.input.report, snakemake.output[0], snakemake.params.preset,
                          snakemake.params.command, snakemake.params.physics, snakemake.params.analysis)
    print(f"kept {len(meta['figures'])} figures and {len(meta['tables'])} tables in {snakemake.output[0]}")
