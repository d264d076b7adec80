import sys

sys.path.insert(0, str(__import__("pathlib").Path(snakemake.scriptdir)))
from _log import logged  # noqa: E402

with logged(snakemake):
    import numba

    from hopper_sim.io.run_checks import check_run
    from hopper_sim.run_file import simulate_to_file, warm_kernels
    from hopper_sim.scene.checkpoint import StaleCheckpoint

    numba.set_num_threads(snakemake.threads)  # Snakemake sets OMP_NUM_THREADS, not numba's
    scene = dict(snakemake.params.scene)
    out = snakemake.output[0]
    try:  # compiled by one run at a time, the others wait and load (run_file.warm_kernels)
        print(f"kernels ready in {warm_kernels(scene):.1f} s")
    except Exception as exc:  # a speed-up only: the run compiles what it needs itself
        print(f"kernel warm-up skipped ({type(exc).__name__}: {exc})")
    try:  # a job restarted after a kill or a cluster time limit continues where it was
        rec = simulate_to_file(scene, out, resume=True, progress=False, check=check_run)
    except StaleCheckpoint as exc:
        print(f"{exc}: starting afresh")
        rec = simulate_to_file(scene, out, resume=False, progress=False, check=check_run)
    resumed = f", resumed {rec.resumed} time(s)" if rec.resumed else ""
    print(f"{rec.status}: empty time {rec.empty_time} s, {len(rec.jam_time)} jams, "
          f"{rec.wall_time:.1f} s wall{resumed}")
