"""The scene's CLI commands: ``hopper-sim run`` and ``hopper-sim validate``."""

from __future__ import annotations



def _run(args):
    from ..analysis.flux import steady_mass_rate
    from ..cli import emit
    from ..io.netcdf import to_dataset, write_atomic
    from . import config
    from .discharge import run_discharge

    overrides = list(args.set or [])
    if args.seed is not None:
        overrides.append(f"seed={args.seed}")
    if args.threads is not None:
        overrides.append(f"threads={args.threads}")
    cfg = config.load(args.scene, overrides)
    rec = run_discharge(cfg)
    ds = to_dataset(rec)
    rate = steady_mass_rate(ds)
    ds["steady_mass_rate"] = ((), rate, {"units": "kg s-1",
                                         "long_name": "steady discharge rate from exit times"})
    write_atomic(ds, args.out)
    summary = {
        "status": rec.status, "empty_time_s": rec.empty_time,
        "jams": len(rec.jam_time), "kicks": len(rec.kick_time), "residual": rec.residual,
        "steady_rate_g_per_s": rate * 1e3, "mass_discharged_g": float(ds.mass_discharged) * 1e3,
        "wall_time_s": rec.wall_time, "particle_steps_per_s": float(ds.particle_steps_per_second),
        "dt_s": rec.dt, "fill_time_s": rec.fill_time, "out": str(args.out)}
    emit(summary, as_json=True)


def _validate(args):
    from . import config

    cfg = config.load(args.scene, args.set or [])
    print(f"{args.scene}: valid (theta = {cfg['hopper']['angle']} deg, D = {cfg['hopper']['opening']} m, "
          f"{cfg['particles']['count']} particles, {cfg['material']['model']})")


def add_parsers(sub):
    r = sub.add_parser("run", help="simulate one discharge into a netCDF file")
    r.add_argument("scene", help="scene config (YAML); empty file = the thesis scene")
    r.add_argument("--out", required=True, help="netCDF file to write")
    r.add_argument("--seed", type=int, default=None)
    r.add_argument("--threads", type=int, default=None)
    r.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config key")
    r.set_defaults(func=_run)
    v = sub.add_parser("validate", help="check a scene config")
    v.add_argument("scene")
    v.add_argument("--set", action="append", metavar="KEY=VALUE")
    v.set_defaults(func=_validate)
