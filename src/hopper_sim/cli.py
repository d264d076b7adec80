"""hopper-sim: run | validate | collide | bench."""

from __future__ import annotations

import argparse
import json
import math
import sys

from .errors import ParameterError, SimulationError


def _collide(args):
    from .collide import calibrated, collide
    from .engine.simulation import ContactModel

    contact = ContactModel(
        model=args.model, youngs=args.youngs, poisson=args.poisson, density=args.density,
        wall_youngs=args.wall_youngs, wall_poisson=args.wall_poisson,
        damping=args.damping if args.damping is not None else 0.0,
        yield_force=args.yield_force if args.yield_force is not None else math.inf,
        friction=args.friction, wall_friction=args.friction).validate()
    if args.target_restitution is not None:
        if args.at_speed is None:
            raise ParameterError("--target-restitution needs --at-speed V (m/s)")
        contact = calibrated(contact, args.target_restitution, args.at_speed, diameter=args.diameter,
                             diameter2=args.diameter2, wall=args.wall)
    elif args.model == "elastic" and args.damping is None or args.model == "plastic" and args.yield_force is None:
        # The project default (SPEC 2): e = 0.7 at 0.5 m/s on the same pair.
        contact = calibrated(contact, 0.7, 0.5, diameter=args.diameter, diameter2=args.diameter2,
                             wall=args.wall)
    res = collide(contact, args.diameter, args.diameter2, args.speed, args.angle, args.wall, dt=args.dt)
    out = res.as_dict()
    out.update(model=contact.model, youngs=contact.youngs, poisson=contact.poisson,
               density=contact.density, friction=contact.friction, speed=args.speed,
               angle=args.angle, wall=args.wall)
    emit(out, args.json)


def _bench(args):
    from .bench import run_bench

    emit(run_bench(args.particles, args.steps, args.threads, args.dt, args.model, args.friction), args.json)


def emit(result: dict, as_json: bool):
    """Print a result as one JSON object (numpy scalars as floats, inf and NaN as null) or as
    aligned key-value lines."""
    clean = {k: (float(v) if hasattr(v, "item") else v) for k, v in result.items()}
    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in clean.items()}
    if as_json:
        print(json.dumps(clean))
    else:
        for k, v in clean.items():
            print(f"{k:28s} {v}")


def _positive(name):
    def conv(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}")
        if not v > 0 or not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name} = {text} is out of range: allowed (0, inf)")
        return v
    return conv


def build_parser():
    p = argparse.ArgumentParser(prog="hopper-sim", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    c = sub.add_parser("collide", help="one binary (or particle-wall) impact on the real engine")
    c.add_argument("--speed", type=_positive("--speed"), default=0.5, help="relative speed, m/s")
    c.add_argument("--angle", type=float, default=0.0, help="impact angle from the normal, degrees")
    c.add_argument("--wall", action="store_true", help="particle on a flat wall instead of a pair")
    c.add_argument("--model", choices=["elastic", "plastic"], default="plastic")
    c.add_argument("--diameter", type=_positive("--diameter"), default=0.00602, help="m")
    c.add_argument("--diameter2", type=_positive("--diameter2"), default=None, help="m (default: same)")
    c.add_argument("--youngs", type=float, default=4.8e6, help="Pa")
    c.add_argument("--poisson", type=float, default=0.5)
    c.add_argument("--density", type=float, default=1035.0, help="kg/m^3")
    c.add_argument("--wall-youngs", type=float, default=math.inf, help="Pa (default: rigid)")
    c.add_argument("--wall-poisson", type=float, default=0.0)
    c.add_argument("--friction", type=float, default=0.0, help="mu (particle-particle and wall)")
    c.add_argument("--damping", type=float, default=None, help="beta of the elastic law, kg/(m s)")
    c.add_argument("--yield-force", type=float, default=None, help="F_y of the plastic law, N")
    c.add_argument("--dt", type=_positive("--dt"), default=None, help="s (default: automatic)")
    c.add_argument("--target-restitution", type=float, default=None)
    c.add_argument("--at-speed", type=_positive("--at-speed"), default=None, help="m/s")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=_collide)

    b = sub.add_parser("bench", help="throughput on a settled dense bed of the thesis mixture")
    b.add_argument("--particles", type=int, default=8750)
    b.add_argument("--steps", type=int, default=2000)
    b.add_argument("--threads", type=int, default=None)
    b.add_argument("--dt", type=_positive("--dt"), default=2e-5)
    b.add_argument("--model", choices=["elastic", "plastic"], default="plastic")
    b.add_argument("--friction", type=float, default=0.5)
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=_bench)

    from .scene import commands  # run | validate, defined beside the scene
    commands.add_parsers(sub)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except (ParameterError, SimulationError) as exc:
        print(f"hopper-sim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
