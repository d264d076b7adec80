import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    from hopper_sim.figures.movie import make_movie

    # Real time (the run's own frame rate), coloured by speed: what hopper-sim movie does by default.
    print(make_movie(snakemake.input[0], snakemake.output[0], width=snakemake.params.width))
