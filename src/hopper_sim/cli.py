"""hopper-sim: run | validate | collide | bench | movie | flux-ratio | flux-parts | beverloo | arches."""

from __future__ import annotations

import math
import os
import sys
import warnings

from . import run_command
from .cli_types import Parser, emit, finite, integer_at_least, positive, thread_count
from .errors import ParameterError, RunStopped, SimulationError


def _collide(args):
    from .collide import calibrated, check_impact, collide
    from .contact.units import NORMAL_LAWS, ContactModel

    contact = ContactModel(
        model=args.model, youngs=args.youngs, poisson=args.poisson, density=args.density,
        wall_youngs=args.wall_youngs, wall_poisson=args.wall_poisson,
        damping=args.damping if args.damping is not None else 0.0,
        yield_force=args.yield_force if args.yield_force is not None else math.inf,
        damping_ratio=args.damping_ratio if args.damping_ratio is not None else 0.0,
        friction=args.friction, wall_friction=args.friction, rolling=args.rolling,
        rolling_friction=args.rolling_friction).validate(args.shape)
    pair = dict(diameter=args.diameter, diameter2=args.diameter2, wall=args.wall, shape=args.shape,
                thickness=args.thickness)
    calibrate = None if getattr(args, NORMAL_LAWS[args.model].calibrated) is not None else (
        (0.7, 0.5) if args.target_restitution is None else (args.target_restitution, args.at_speed or 0.5))
    check_impact(contact, speed=args.speed, calibrate=calibrate, **pair)  # before calibrating
    if args.target_restitution is not None:
        if args.at_speed is None:
            raise ParameterError("--target-restitution needs --at-speed V (m/s)")
        contact = calibrated(contact, args.target_restitution, args.at_speed, **pair)
    elif getattr(args, NORMAL_LAWS[args.model].calibrated) is None:
        # The project default (docs/model.md#contact-laws): e = 0.7 at 0.5 m/s on the same pair.
        contact = calibrated(contact, 0.7, 0.5, **pair)
    res = collide(contact, args.diameter, args.diameter2, args.speed, args.angle, args.wall, dt=args.dt,
                  shape=args.shape, thickness=args.thickness)
    out = res.as_dict()
    out.update(model=contact.model, shape=args.shape, youngs=contact.youngs, poisson=contact.poisson,
               density=contact.density, friction=contact.friction, rolling=contact.rolling,
               rolling_friction=contact.rolling_friction, speed=args.speed, angle=args.angle,
               wall=args.wall)
    emit(out, args.json)


def _bench(args):
    from .bench import run_bench

    emit(run_bench(args.particles, args.steps, args.threads, args.dt, args.model, args.friction), args.json)


def _movie(args):
    from .figures.movie import make_movie
    from .io.run_checks import RunFileError

    try:  # make_movie refuses an --out it cannot write or that is its run file, then a bad width
        out = make_movie(args.run, args.out, fps=args.fps, duration=args.duration, colour=args.colour,
                         width=args.width, every=args.every, speed_max=args.speed_max,
                         photoelastic=args.photoelastic, fringe_value=args.fringe_value)
    except (RunFileError, ValueError) as exc:
        raise ParameterError(str(exc)) from exc
    emit(out, args.json)


# bench.MIN_PARTICLES and bench.BED_DT, repeated so that building the parser does not import the
# engine (a test checks they agree).
BENCH_MIN_PARTICLES = 12
BENCH_DT = 2e-5


def _open_runs(paths):
    """Every run file read and checked (``io.run_reader.read_runs``), or one ParameterError
    naming the first that is not a usable record or repeats another."""
    from .io.run_checks import RunFileError
    from .io.run_reader import read_runs

    try:
        return read_runs(paths)
    except RunFileError as exc:
        raise ParameterError(str(exc)) from exc


def _case(ds) -> dict:
    """The angle and opening of a checked run, from its embedded scene."""
    from .io.netcdf import scene_of

    hopper = scene_of(ds)["hopper"]
    return {"angle": float(hopper["angle"]), "opening": float(hopper["opening"])}


def _scene_less(scene, keys):
    """``scene`` without ``keys`` (top-level names or head.tail pairs)."""
    scene = {k: (dict(v) if isinstance(v, dict) else v) for k, v in scene.items()}
    for key in keys:
        head, _, tail = key.partition(".")
        if tail and isinstance(scene.get(head), dict):
            scene[head].pop(tail, None)
        elif not tail:
            scene.pop(head, None)
    return scene


def _check_one_model(paths, datasets, allowed, same, purpose):
    """ParameterError naming the first run whose scene, less the ``allowed`` keys, differs from
    the first run's, and the keys it differs in."""
    from .io.netcdf import scene_of

    first = _scene_less(scene_of(datasets[0]), allowed)
    for path, ds in zip(paths, datasets):
        model = _scene_less(scene_of(ds), allowed)
        if model != first:
            diff = sorted(k for k in set(first) | set(model) if first.get(k) != model.get(k))
            raise ParameterError(f"{path}: not the same {same} as {paths[0]} (differs in "
                                 f"{', '.join(diff)}); {purpose} (allowed to differ: {', '.join(allowed)})")


# Scene keys a box correction may differ in: the container and what scales with it, and how a
# run is recorded. Anything else (the model, the case) must be the same on both sides.
BOX_KEYS = ("container", "particles.count", "time", "output", "seed")


def _flux_ratio(args):
    from .analysis.calibration import box_flux_ratio

    runs = _open_runs(args.full + args.small)  # a run on both sides is a run given twice
    full, small = runs[:len(args.full)], runs[len(args.full):]
    _check_one_model(args.full + args.small, full + small, BOX_KEYS, "model and case",
                     "a box correction compares one model's runs in two containers")
    try:
        out = box_flux_ratio(full, small)
    except ValueError as exc:
        raise ParameterError(str(exc)) from exc
    out.update(_case(full[0]))
    emit(out, args.json)


def _flux_parts(args):
    from .analysis.flux import check_fractions, part_mass_rates

    try:
        check_fractions(args.at)
    except ValueError as exc:
        raise ParameterError(f"--at: {exc}") from exc
    results = []  # every file is read and cut before anything is printed
    for path, ds in zip(args.runs, _open_runs(args.runs)):
        try:
            parts = part_mass_rates(ds, args.at)
        except ValueError as exc:
            raise ParameterError(f"{path}: {exc}") from exc
        out = {"run": path, **_case(ds),
               "emptied": bool(ds.emptied), "empty_time_s": float(ds.empty_time) if bool(ds.emptied) else None,
               "jams": int(ds.n_jams), "mass_discharged_g": float(ds.exit_mass.sum()) * 1e3}
        for a, b, sec, rate in parts:
            out[f"g_per_s_{100 * a:g}_{100 * b:g}"] = rate
            out[f"seconds_{100 * a:g}_{100 * b:g}"] = sec
        results.append(out)
    for out in results:
        emit(out, args.json)


# Scene keys the runs of one Beverloo fit may differ in: the case, the seed and how a run is
# recorded. The container stays: a whole-discharge flux depends on the fill.
FIT_KEYS = ("hopper.angle", "hopper.opening", "seed", "time", "output")


def _beverloo(args):
    import pandas as pd

    from .analysis.calibration import runs_beverloo
    from .analysis.tables import run_row

    datasets = _open_runs(args.runs)
    _check_one_model(args.runs, datasets, FIT_KEYS, "model and container", "one Beverloo fit takes one model's runs")
    rows = [dict(run_row(ds), path=path) for path, ds in zip(args.runs, datasets)]
    try:
        res = runs_beverloo(pd.DataFrame(rows), args.observable)
    except ValueError as exc:
        raise ParameterError(str(exc)) from exc
    fit = res["fit"]
    out = {"observable": args.observable, "runs": fit.n, "dof": fit.dof, "rmse": fit.rmse,
           "kd_cm": fit.kd, "kd_lo": fit.kd_ci[0], "kd_hi": fit.kd_ci[1], "experiment_kd_cm": res["experiment_kd"]}
    for a, slope in fit.slopes.items():
        out[f"slope_{a:g}"] = slope
        out[f"slope_{a:g}_lo"], out[f"slope_{a:g}_hi"] = fit.slopes_ci[a]
        out[f"experiment_slope_{a:g}"] = res["experiment_slopes"][a]
    for p in res["points"].itertuples():
        case = f"{p.angle:g}deg_{100 * p.opening:g}cm_seed{p.seed}"
        out[f"flux_{case}"] = p.flux
        out[f"fit_{case}"] = p.fit
        out[f"experiment_{case}"] = p.experiment
    emit(out, args.json)


def _arches(args):
    import json

    from .analysis.arches import census
    from .io.run_checks import RunFileError, check_arches, check_run, open_run

    try:
        ds = open_run(args.run)
        check_run(ds, args.run)
        check_arches(ds, args.run)
    except RunFileError as exc:
        raise ParameterError(str(exc)) from exc
    jams = census(ds)
    if args.json:
        print(json.dumps(jams))
        return
    if not jams:
        print(f"{args.run}: no jams, no arches")
    for a in jams:
        span = "—" if a["span"] is None else f"{100 * a['span']:.2f} cm ({a['span_over_D']:.2f} D)"
        angle = "—" if a["max_bond_angle"] is None else f"{a['max_bond_angle']:.1f}°"
        rel = ", ".join(f"{r['time']:.2f} s {'broke it' if r['broke'] else 'held' if r['broke'] is False else '?'}"
                        f" ({1e3 * r['energy']:.3g} mJ)" for r in a["releases"])
        load = "—" if a["load"] is None else f"{a['load']:.3g} N"
        print(f"jam {a['jam']} at {a['time']:.2f} s: {a['size']} members "
              f"[{' '.join(map(str, a['members']))}], span {span}, largest angle {angle}, "
              f"load {load}; releases: {rel or 'none'}")


def _json_flag(parser, text="print one JSON object instead of key-value lines"):
    parser.add_argument("--json", action="store_true", help=text)


def _add_collide(sub):
    from .contact.units import NORMAL_LAWS, ROLLING_LAWS, SHAPES
    from .thesis import SMALL_DIAMETER_M

    c = sub.add_parser("collide", help="one binary (or particle-wall) impact on the real engine",
                       description="One binary (or particle-wall) impact on the real engine; the "
                                   "law's parameters are checked before anything runs.")
    c.add_argument("--speed", type=positive("--speed"), default=0.5, help="relative speed, m/s")
    c.add_argument("--angle", type=finite("--angle"), default=0.0,
                   help="impact angle from the normal, degrees, 0 <= angle < 90")
    c.add_argument("--wall", action="store_true", help="particle on a flat wall instead of a pair")
    c.add_argument("--model", choices=list(NORMAL_LAWS), default="plastic",
                   help="normal law: " + "; ".join(f"{n}: {u.source}" for n, u in NORMAL_LAWS.items()))
    c.add_argument("--shape", choices=list(SHAPES), default="sphere",
                   help="sphere (Hertz point contact) or disk (Hertz line contact, --thickness long)")
    c.add_argument("--thickness", type=positive("--thickness"), default=0.0032,
                   help="m, the disks' length (disks only)")
    c.add_argument("--rolling", choices=list(ROLLING_LAWS), default="none", help="rolling resistance law")
    c.add_argument("--rolling-friction", type=finite("--rolling-friction"), default=0.0,
                   help="mu_r of the rolling law (the torque is capped at mu_r R* F_n)")
    c.add_argument("--diameter", type=positive("--diameter"), default=SMALL_DIAMETER_M, help="m")
    c.add_argument("--diameter2", type=positive("--diameter2"), default=None,
                   help="m, of the second particle (default: --diameter)")
    c.add_argument("--youngs", type=finite("--youngs"), default=4.8e6, help="Young's modulus, Pa")
    c.add_argument("--poisson", type=finite("--poisson"), default=0.5, help="Poisson's ratio, -1 < nu <= 0.5")
    c.add_argument("--density", type=finite("--density"), default=1035.0, help="kg/m^3")
    c.add_argument("--wall-youngs", type=finite("--wall-youngs", hint=" (leave it out for a rigid wall)"),
                   default=math.inf,
                   help="Young's modulus of the wall, Pa (default: rigid)")
    c.add_argument("--wall-poisson", type=finite("--wall-poisson"), default=0.0, help="Poisson's ratio of the wall")
    c.add_argument("--friction", type=finite("--friction"), default=0.0,
                   help="mu, particle-particle and particle-wall")
    c.add_argument("--damping", type=finite("--damping"), default=None,
                   help="beta of the elastic law, kg/(m s) (default: calibrated to e = 0.7 at 0.5 m/s)")
    c.add_argument("--yield-force", type=finite("--yield-force"), default=None,
                   help="F_y of the plastic law, N (default: calibrated to e = 0.7 at 0.5 m/s)")
    c.add_argument("--damping-ratio", type=finite("--damping-ratio"), default=None,
                   help="gamma of the restitution law (default: calibrated to e = 0.7 at 0.5 m/s)")
    c.add_argument("--dt", type=positive("--dt"), default=None, help="time step, s (default: automatic)")
    c.add_argument("--target-restitution", type=finite("--target-restitution"), default=None,
                   help="calibrate beta, F_y or gamma to this restitution at --at-speed (default: 0.7 at 0.5 m/s "
                        "when --damping / --yield-force is not given)")
    c.add_argument("--at-speed", type=positive("--at-speed"), default=None,
                   help="m/s, the speed of --target-restitution (default: none; required with it)")
    _json_flag(c)
    c.set_defaults(func=_collide)


def _add_bench(sub):
    from .contact.units import NORMAL_LAWS

    b = sub.add_parser("bench", help="throughput on a settled dense bed of the thesis mixture",
                       description="Throughput (particle-steps per second) on a settled dense bed of "
                                   "the thesis mixture in a closed box.")
    b.add_argument("--particles", type=integer_at_least("--particles", BENCH_MIN_PARTICLES), default=8750,
                   help=f"particles in the bed, at least {BENCH_MIN_PARTICLES} (the box, 0.43 m x sqrt(N/8750) "
                        f"wide, must hold two of the largest beads side by side)")
    b.add_argument("--steps", type=integer_at_least("--steps", 1), default=2000, help="time steps timed")
    b.add_argument("--threads", type=thread_count("--threads"), default=None,
                   help="numba threads, 1 to numba.config.NUMBA_NUM_THREADS (default: numba's current count)")
    b.add_argument("--dt", type=positive("--dt"), default=BENCH_DT, help="time step, s")
    b.add_argument("--model", choices=[n for n, u in NORMAL_LAWS.items() if "sphere" in u.shapes],
                   default="plastic", help="normal law")
    b.add_argument("--friction", type=finite("--friction"), default=0.5, help="mu, particles and walls")
    _json_flag(b)
    b.set_defaults(func=_bench)


def _add_movie(sub):
    m = sub.add_parser("movie", help="an MP4 movie of a run file (walls, particles coloured by speed or size)",
                       description="An MP4 movie (H.264) of a run file's frames: the walls it stores, the "
                                   "particles coloured by speed or size, a time stamp. Uses the ffmpeg "
                                   "bundled with imageio-ffmpeg; the file appears complete or not at all.")
    m.add_argument("run", help="run file (netCDF, with frames)")
    m.add_argument("--out", required=True, help="MP4 file to write; its folder is created if missing")
    rate = m.add_mutually_exclusive_group()
    rate.add_argument("--fps", type=positive("--fps"), default=None,
                      help="movie frames per second, at most 60 (default: real time, the run's frame rate)")
    rate.add_argument("--duration", type=positive("--duration"), default=None,
                      help="length of the movie in seconds instead of --fps (default: none)")
    m.add_argument("--every", type=integer_at_least("--every", 1), default=1,
                   help="use every n-th frame of the run")
    m.add_argument("--colour", "--color", dest="colour", choices=["speed", "size"], default="speed",
                   help="colour particles by speed |v| or by diameter")
    m.add_argument("--speed-max", type=positive("--speed-max"), default=None,
                   help="top of the speed colour scale, m/s (default: the 99th percentile of the run's speeds)")
    m.add_argument("--photoelastic", action="store_true",
                   help="each disk's synthetic photoelastic intensity between crossed circular polarisers "
                        "(hopper_sim.figures.photoelastic: the stress of its contact forces, from each frame's "
                        "overlaps) instead of --colour")
    m.add_argument("--fringe-value", type=positive("--fringe-value"), default=None,
                   help="f_sigma of the disks, N/m, with --photoelastic (default: two fringes at a disk's "
                        "centre under the 99th percentile of the movie's contact forces)")
    m.add_argument("--width", type=integer_at_least("--width", 64), default=480,
                   help="frame width in pixels (rounded to a multiple of 16)")
    _json_flag(m)
    m.set_defaults(func=_movie)


def _add_flux_ratio(sub):
    f = sub.add_parser("flux-ratio", help="a calibration's box correction from runs of one model and case",
                       description="The box correction of calibration.flux_ratio at one case: the "
                                   "full-size runs' flux over the whole discharge (their particles' "
                                   "cross-section over the empty time, the experiment's definition) "
                                   "over the small container's steady rate (20-80 % of the "
                                   "discharge), seed means of each, in the runs' own units; with its "
                                   "standard error from the seed scatter of each side.")
    f.add_argument("--full", nargs="+", required=True, help="emptied full-size run files")
    f.add_argument("--small", nargs="+", required=True, help="run files in the calibration's container")
    _json_flag(f)
    f.set_defaults(func=_flux_ratio)


def _add_flux_parts(sub):
    fp = sub.add_parser("flux-parts", help="a run's mass flux over successive parts of its discharge",
                        description="Each run's discharged mass cut at the given fractions: the mass "
                                    "flux (g/s) and the seconds of each part, from the plate's "
                                    "removal to the empty time (to the end for a run that did not "
                                    "empty), stops at jams included as the experiment's flux "
                                    "counts them. Shows where a whole discharge is slower than "
                                    "its steady part.")
    fp.add_argument("runs", nargs="+", help="run files")
    fp.add_argument("--at", nargs="+", type=float, default=[0.1, 0.5, 0.9],
                    help="the fractions of the discharged mass that cut the parts")
    _json_flag(fp, text="print one JSON object per run instead of key-value lines")
    fp.set_defaults(func=_flux_parts)


def _add_beverloo(sub):
    bv = sub.add_parser("beverloo", help="the Beverloo fit of one model's runs beside the experiment's lines",
                        description="One kd and a slope per angle fitted to flux^(2/3) against the "
                                    "opening over the given runs of one model and container, each "
                                    "run's flux taken as the experiment's mass flux (the same "
                                    "cross-section rate of its disks, g/s), with 95 % intervals; "
                                    "beside the experiment's kd, slopes and line at each case. "
                                    "Runs at the same case (seeds) enter as separate points.")
    bv.add_argument("runs", nargs="+", help="run files of one model and container, at two openings or more")
    bv.add_argument("--observable", choices=("empty_time", "flowing_time", "steady_rate"), default="empty_time",
                    help="each run's flux: its fill over its empty time, stops at jams included (the "
                         "experiment's own measure), over that time less the stops between each jam "
                         "and the tap that freed it, or its steady rate over 20-80 %% of the discharge")
    _json_flag(bv)
    bv.set_defaults(func=_beverloo)


def _add_arches(sub):
    ar = sub.add_parser("arches", help="the arch that blocked the outlet at each jam of a run",
                        description="The arch census of a run file: at each jam, the chain of "
                                    "load-bearing contacts across the outlet (hopper_sim.scene.arches): "
                                    "its members left to right, span, Lozano et al.'s largest angle, "
                                    "the load on its feet, and whether each release broke it. A run "
                                    "without jams has an empty census.")
    ar.add_argument("run", help="run file (netCDF)")
    _json_flag(ar, text="print a JSON list, one object per jam (jam, time, members, x, y, radius, span, "
                        "max_bond_angle, ...)")
    ar.set_defaults(func=_arches)


# The subcommands in the order --help lists them: each adds its parser (arguments, handler).
SUBCOMMANDS = (_add_collide, _add_bench, _add_movie, _add_flux_ratio, _add_flux_parts, _add_beverloo,
               _add_arches, run_command.add_parsers)  # the last: run | validate


def build_parser():
    from . import __version__

    p = Parser(prog="hopper-sim", description=__doc__)
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="{run,validate,collide,bench,movie,flux-ratio,flux-parts,beverloo,arches}")
    for add in SUBCOMMANDS:
        add(sub)
    return p


def _show_warnings():
    """A warnings.showwarning that prints each distinct warning once, on one line."""
    seen = set()

    def show(message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split())
        if text not in seen:
            seen.add(text)
            print(f"hopper-sim: warning: {text}", file=sys.stderr)
    return show


def main(argv=None):
    """Exit codes: 0 done, 2 bad input (one line on stderr, before any computation) or a run that
    blew up, 130 interrupted (Ctrl-C), 143 stopped by SIGTERM (a run saves its checkpoint first:
    130 then too), 141 the reader of its output went away (``| head``: quietly, as a shell
    command on SIGPIPE)."""
    prog = "hopper-sim"
    try:
        args = build_parser().parse_args(argv)
        prog = f"hopper-sim {args.command}"
        with warnings.catch_warnings():
            warnings.showwarning = _show_warnings()
            args.func(args)
        sys.stdout.flush()  # a closed pipe fails here, not at exit
    except BrokenPipeError:
        # Python's recipe (library/signal, "Note on SIGPIPE"): what is still buffered goes to
        # devnull, so that the flush at exit does not fail again.
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):  # a stdout without a descriptor (a test's capture)
            pass
        return 141
    except (ParameterError, SimulationError) as exc:
        print(f"{prog}: error: {' '.join(str(exc).splitlines())}", file=sys.stderr)
        return 2
    except RunStopped as exc:  # a signal, answered with a checkpoint: 128 + its number, as a shell reports it
        again = "; the same command with --resume continues it" if exc.checkpoint is not None else ""
        print(f"{prog}: {exc}{again}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
