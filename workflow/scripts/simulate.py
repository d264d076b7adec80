import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import numba

    from hopper_sim.io.netcdf import to_dataset, write_atomic
    from hopper_sim.scene.discharge import run_discharge

    numba.set_num_threads(snakemake.threads)  # Snakemake sets OMP_NUM_THREADS, not numba's
    scene = dict(snakemake.params.scene)
    rec = run_discharge(scene, progress=False)
    write_atomic(to_dataset(rec), snakemake.output[0])
    print(f"{rec.status}: empty time {rec.empty_time} s, {len(rec.jam_time)} jams, "
          f"{rec.wall_time:.1f} s wall")
