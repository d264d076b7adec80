"""``hopper-sim run`` and ``hopper-sim validate``: one scene config to one run file."""

from __future__ import annotations

from . import run_file
from .analysis.flux import steady_mass_rate
from .cli_types import emit, integer_at_least, thread_count
from .io.netcdf import to_dataset
from .outputs import check_out
from .scene import config


def _run(args):
    overrides = list(args.set or [])
    if args.seed is not None:
        overrides.append(f"seed={args.seed}")
    if args.threads is not None:
        overrides.append(f"threads={args.threads}")
    cfg = config.load(args.scene, overrides)
    check_out(args.out, inputs=[args.scene])
    rec = run_file.simulate_to_file(cfg, args.out, resume=args.resume)
    ds = to_dataset(rec, frames=False)
    rate = steady_mass_rate(ds)
    summary = {
        "status": rec.status, "empty_time_s": rec.empty_time,
        "jams": len(rec.jam_time), "kicks": len(rec.kick_time), "residual": rec.residual,
        "steady_rate_g_per_s": rate * 1e3, "mass_discharged_g": float(ds.mass_discharged) * 1e3,
        "wall_time_s": rec.wall_time, "particle_steps_per_s": float(ds.particle_steps_per_second),
        "dt_s": rec.dt, "fill_time_s": rec.fill_time, "max_overlap_ratio": rec.max_overlap,
        "deep_contacts_max": rec.deep_contacts_max, "resumed": rec.resumed, "out": str(args.out)}
    emit(summary, as_json=True)


def _validate(args):
    cfg = config.load(args.scene, args.set or [])
    print(f"{args.scene}: valid (theta = {cfg['hopper']['angle']} deg, D = {cfg['hopper']['opening']} m, "
          f"{cfg['particles']['count']} particles, {cfg['material']['model']})")


def add_parsers(sub):
    r = sub.add_parser("run", help="simulate one discharge into a netCDF file",
                       description="Simulate one discharge into a netCDF file. The scene, the "
                                   "overrides and --out are checked before anything runs.")
    r.add_argument("scene", help="scene config (YAML); an empty file is the thesis scene")
    r.add_argument("--out", required=True,
                   help="netCDF file to write (required); its folder is created if missing")
    r.add_argument("--seed", type=integer_at_least("--seed", 0), default=None,
                   help="seed, >= 0 (default: the scene's seed key, 0 if unset)")
    r.add_argument("--threads", type=thread_count("--threads"), default=None,
                   help="numba threads, 1 to numba.config.NUMBA_NUM_THREADS (default: the scene's "
                        "threads key, 1 if unset)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scene key, value in YAML, e.g. hopper.opening=0.035; repeatable "
                        "(default: none)")
    r.add_argument("--resume", action="store_true",
                   help="continue from the checkpoint OUT.checkpoint left by an interrupted run of the "
                        "same scene, if there is one; the result is bit-identical to an "
                        "uninterrupted run")
    r.set_defaults(func=_run)
    v = sub.add_parser("validate", help="check a scene config",
                       description="Check a scene config with the checks of run, without running it.")
    v.add_argument("scene", help="scene config (YAML); an empty file is the thesis scene")
    v.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scene key, value in YAML; repeatable (default: none)")
    v.set_defaults(func=_validate)
