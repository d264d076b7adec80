"""One discharge of the hopper: fill, release at t = 0, exits, jams and their release, empty time.

The simulation side of docs/model.md#jam-rules: every ``time.check_interval`` s the particles ``empty.exit_margin``
below the outlet leave, frames and force snapshots are taken, and ``flow_rules.DischargeRules``
gives its verdict on what an experimenter would see: go on, release a jam (``jam_release``: a
tap or a kick, escalating, within an energy bound), or stop emptied, jammed, or at
``time.max_time``. None of these is an error."""

from __future__ import annotations

import contextlib
import math
import signal
import sys
import threading
import time as _time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..engine.contacts import contact_forces
from ..errors import RunStopped
from ..io.frames import FrameSpool, SpoolMismatch
from . import arches, checkpoint
from .build import build
from .flow_rules import RELEASE, STOP, DischargeRules, FlowMonitor, near_outlet, outlet_rms_speed
from .fill import FillStopped, settle
from .jam_release import ReleasePolicy

FRAMES_DIR = "frames"


def _monitor_list(name):
    """A RunRecord attribute that is its flow monitor's list of that name."""
    return property(lambda rec: getattr(rec.monitor, name))


@dataclass
class RunRecord:
    cfg: dict
    radius: np.ndarray
    mass: np.ndarray
    dt: float
    damping: float
    yield_force: float
    monitor: FlowMonitor
    fill_time: float = 0.0
    kick_speed: list = field(default_factory=list)    # per kick or tap: m/s given
    kick_impulse: list = field(default_factory=list)  # (px, py) kg m/s given
    kick_energy: list = field(default_factory=list)   # J of kinetic energy added
    kick_energy_fraction: list = field(default_factory=list)  # that, over M g d of the bed left
    exit_time: list = field(default_factory=list)
    exit_particle: list = field(default_factory=list)
    frame_time: list = field(default_factory=list)
    frame_deep_contacts: list = field(default_factory=list)
    frames: FrameSpool | None = None                    # positions, velocities, spins on disk
    snapshots: list = field(default_factory=list)      # (time, kind, contact dict, positions)
    # The walls as the engine has them (x0, y0, x1, y1), their names, and which are there
    # during the discharge (the slide plate is removed at t = 0); written into the run file.
    wall_segments: np.ndarray | None = None
    wall_names: tuple = ()
    wall_present: np.ndarray | None = None
    status: str = "running"
    empty_time: float = math.nan
    end_time: float = 0.0
    steps: int = 0
    wall_time: float = 0.0
    particle_steps: float = 0.0
    max_overlap: float = 0.0           # deepest overlap / smaller radius, fill included
    max_overlap_time: float = math.nan # s since the plate went (negative: during the fill)
    max_overlap_position: tuple = (math.nan, math.nan)
    deep_contacts_max: int = 0         # most contacts beyond overlap.record at one step
    resumed: int = 0                   # times this run was resumed from a checkpoint
    # Where the wall time went (s): settle (the fill, all of it), and in the discharge the
    # compiled steps, the list rebuilds and the rest (checks, frames, snapshots, kicks).
    phase_seconds: dict = field(default_factory=dict)
    rebuilds: dict = field(default_factory=dict)  # counts: settle, discharge, forced
    # The arch census (scene.arches): one entry per stopped flow looked at, at each jam before
    # each release and when a run ends jammed; members and their data flat, arch_size apiece.
    arch_time: list = field(default_factory=list)       # s
    arch_jam: list = field(default_factory=list)        # the jam (index into jam_time)
    arch_kick: list = field(default_factory=list)       # the release that followed (-1: none)
    arch_size: list = field(default_factory=list)       # members (0: no spanning chain)
    arch_span: list = field(default_factory=list)       # m, between the end contacts
    arch_max_bond_angle: list = field(default_factory=list)  # degrees
    arch_load: list = field(default_factory=list)       # N, vertical wall reaction on the feet
    arch_member: list = field(default_factory=list)     # particle indices, left to right
    arch_x: list = field(default_factory=list)          # m, of each member at the census
    arch_y: list = field(default_factory=list)
    arch_radius: list = field(default_factory=list)     # m
    arch_bond_angle: list = field(default_factory=list)  # degrees, one per member

    # The jam and release times are the flow monitor's own lists, read through.
    jam_time = _monitor_list("jam_time")
    jam_detected = _monitor_list("jam_detected")
    restart_time = _monitor_list("restart_time")
    kick_time = _monitor_list("kick_time")
    kick_released = _monitor_list("kick_released")

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k != "frames"}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.frames = None

    @property
    def frames_pos(self):
        return self._frames("pos")

    @property
    def frames_vel(self):
        return self._frames("vel")

    @property
    def frames_omega(self):
        return self._frames("omega")

    def _frames(self, name):
        if self.frames is None:
            return np.zeros((0, self.radius.size, 2))
        return self.frames.array(name)

    @property
    def residual(self):
        return int(self.radius.size - len(self.exit_time))

    @property
    def emptied(self):
        return self.status == "emptied"


checkpoint.register(RunRecord, FlowMonitor)  # every field of theirs travels in a checkpoint


class CheckpointSetAside(UserWarning):
    """A checkpoint that was not what its run saved was set aside; the run started afresh."""


class _Progress:
    """A progress bar on a terminal (simulated time, particles left, jams, ETA); silent in a pipe."""

    def __init__(self, total, enabled, desc="discharge"):
        self.bar = None
        if enabled:
            from tqdm import tqdm
            fmt = "{desc}: {elapsed} {postfix}" if total is None else None
            self.bar = tqdm(total=total, unit="particle", desc=desc, file=sys.stderr, bar_format=fmt)

    def status(self, **fields):
        if self.bar is not None:
            self.bar.set_postfix(**fields)

    def update(self, exits, t, left, jams):
        if self.bar is not None:
            self.bar.update(exits)
            self.bar.set_postfix(t=f"{t:.2f}s", left=left, jams=jams, refresh=False)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _frame(rec, eng, t):
    """A frame, by particle (``Engine.ids``: the engine renumbers its slots by place)."""
    pos = np.full((eng.n, 2), np.nan, np.float32)
    vel = np.full((eng.n, 2), np.nan, np.float32)
    om = np.full(eng.n, np.nan, np.float32)
    a = eng.alive
    who = eng.ids[a]
    pos[who], vel[who], om[who] = eng.pos[a], eng.vel[a], eng.omega[a]
    rec.frame_time.append(t)
    rec.frame_deep_contacts.append(eng.deep_contacts)
    rec.frames.append(pos=pos, vel=vel, omega=om)


def _positions(eng):
    pos = np.full((eng.n, 2), np.nan, np.float32)
    a = eng.alive
    pos[eng.ids[a]] = eng.pos[a]
    return pos


class StopRequest:
    """The signal that asked a run to stop (``stop_on_signals``), None until one did."""

    signum = None


STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT)


@contextlib.contextmanager
def stop_on_signals():
    """While a run is set up, fills and discharges, SIGTERM and SIGINT only ask it to stop: the
    placement stops at its next row, the fill and the discharge save a checkpoint at their next
    check (a fraction of a second) and raise RunStopped, so a kill, Ctrl-C or a cluster's time limit
    (SIGTERM, then SIGKILL after its grace time) loses no work. A second Ctrl-C stops at once. A
    signal the process was started ignoring (a background job's SIGINT) stays ignored; outside
    the main thread, where Python takes no signals, nothing changes. Yields the StopRequest."""
    request = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield request
        return
    previous = {s: signal.getsignal(s) for s in STOP_SIGNALS}

    def ask_to_stop(signum, frame):
        if signum == signal.SIGINT and request.signum is not None:
            raise KeyboardInterrupt
        request.signum = signum
        try:  # a terminal user may wait for the fill: say what happens
            print(f"hopper-sim: {signal.Signals(signum).name}: the run saves a checkpoint at its "
                  "next check and stops (Ctrl-C again: at once)", file=sys.stderr, flush=True)
        except RuntimeError:  # stderr busy in this very thread
            pass

    for s, handler in previous.items():
        if handler is not signal.SIG_IGN:
            signal.signal(s, ask_to_stop)
    try:
        yield request
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


class Discharge:
    """One discharge as a loop of checks whose whole state can be checkpointed and resumed.

    ``workdir`` (e.g. ``run.nc.checkpoint``) holds the streamed frames and the checkpoint; with
    none, frames go to a temporary folder and no checkpoint is written.
    """

    def __init__(self, cfg, progress=None, workdir=None, resume=False, stop=None):
        self.started = _time.perf_counter()
        self.cfg = cfg
        self.stop = StopRequest() if stop is None else stop
        self.workdir = None if workdir is None else Path(workdir)
        self.show = sys.stderr.isatty() if progress is None else progress
        self.wall_before = 0.0
        self.set_aside = None  # where a checkpoint that could not be used went
        try:
            self.scene = build(cfg, stop=self._asked_to_stop)
        except FillStopped:
            raise RunStopped(self.stop.signum, 0.0, None, "placement") from None
        eng = self.eng = self.scene.engine
        jam = cfg["jam"]
        state = self._resumable() if resume and self.workdir is not None else None
        if state is None or state.get("phase") == "fill":
            monitor = FlowMonitor(jam["window"], jam["speed"], jam["max_failed_kicks"])
            self.rec = RunRecord(cfg, eng.by_id(eng.radius), eng.by_id(eng.mass), eng.dt,
                                 self.scene.contact.damping, self.scene.contact.yield_force, monitor)
            frames_dir = None if self.workdir is None else self.workdir / FRAMES_DIR
            self.rec.frames = FrameSpool(eng.n, frames_dir)
            fill_start = None
            if state is not None:  # stopped during the fill (its engine restored): go on with it
                self.rec.resumed = state["resumed"] + 1
                self.wall_before = state["wall_time"]
                fill_start = state["fill_start"]
            self._fill(fill_start)
        self.release = ReleasePolicy.from_config(jam, math.hypot(*eng.gravity))
        self.last_checkpoint = _time.perf_counter()

    def _asked_to_stop(self):
        return self.stop.signum is not None

    def _resumable(self):
        """The checkpoint to go on from, restored if it is of the discharge (None: none, or one
        of the fill, returned to go on with). A checkpoint that is not what was saved is set
        aside, named in a warning, and the run starts afresh; one of another scene or code is
        StaleCheckpoint."""
        try:
            state = checkpoint.load(self.workdir, self.cfg)
            if state is not None and state.get("phase") == "fill":
                bad = [k for k, kind in (("resumed", int), ("wall_time", float), ("fill_start", float))
                       if not isinstance(state.get(k), kind)]
                if bad:
                    raise checkpoint.CorruptCheckpoint(
                        f"checkpoint {self.workdir / checkpoint.CHECKPOINT_FILE} lacks {', '.join(bad)}")
                checkpoint.restore_engine(self.eng, state.get("engine") or {})
            elif state is not None:
                self._restore(state)
            return state
        except checkpoint.CorruptCheckpoint as exc:
            reason = str(exc)
        aside = self.set_aside = checkpoint.set_aside(self.workdir)
        warnings.warn(f"{reason}; set aside as {aside}, the run starts afresh", CheckpointSetAside,
                      stacklevel=2)
        return None

    # Set-up -------------------------------------------------------------------------------
    def _fill(self, start=None):
        """Settle the fill (from where a checkpoint of the fill left it: ``start``, the engine
        time it began at), then remove the plate: t = 0."""
        eng, cfg, rec = self.eng, self.cfg, self.rec
        f, out = cfg["fill"], cfg["output"]
        fill_bar = _Progress(None, self.show, "settling")
        start = eng.t if start is None else start
        try:
            rec.fill_time = settle(eng, f["max_time"], f["kinetic_energy"], drag=f["drag"],
                                   progress=lambda t, ke: fill_bar.status(t=f"{t:.2f}s", ke=f"{ke:.2g}J"),
                                   stop=self._asked_to_stop, start=start)
        except FillStopped:
            saved = None
            if self.workdir is not None:
                self.rec.frames.flush()
                checkpoint.save(self.workdir, dict(
                    phase="fill", cfg=self.cfg, engine=checkpoint.engine_state(eng),
                    fill_start=start, resumed=rec.resumed, wall_time=self._wall()))
                saved = self.workdir / checkpoint.CHECKPOINT_FILE
            raise RunStopped(self.stop.signum, eng.t - start, saved, "fill") from None
        finally:
            fill_bar.close()
        self.fill_steps = eng.step
        self.fill_wall = self._wall()
        self.fill_kernel, self.fill_rebuild = eng.time_kernel, eng.time_rebuild
        self.fill_rebuilds = eng.rebuilds
        eng.walls.active[self.scene.wall_ids["plate"]] = False  # t = 0: the slide plate is removed
        eng.invalidate()
        rec.wall_segments = eng.walls.segments.copy()
        rec.wall_names = tuple(eng.walls.names)
        rec.wall_present = eng.walls.active.copy()
        self.t_start = eng.t
        self.rng = np.random.default_rng([cfg["seed"], 1])  # kicks: a stream of their own
        self.force_times = sorted(out["force_times"])
        self.jam_snapshots = math.inf if out["forces_at_jams"] is None else out["forces_at_jams"]
        self.next_frame = 0.0
        if out["frames_per_second"] > 0:
            _frame(rec, eng, 0.0)
            self.next_frame = 1.0 / out["frames_per_second"]

    LOOP_STATE = ("fill_steps", "t_start", "force_times", "jam_snapshots", "next_frame",
                  "fill_wall", "fill_kernel", "fill_rebuild", "fill_rebuilds")

    def _restore(self, state):
        """Go on from a checkpoint of the discharge; CorruptCheckpoint, before the engine is
        touched, if its frames spool is not the one it saw."""
        rec = state.get("record")
        missing = [k for k in self.LOOP_STATE + ("rng", "wall_time", "frames_sha256")
                   if k not in state]
        if not isinstance(rec, RunRecord) or missing:
            raise checkpoint.CorruptCheckpoint(f"checkpoint {self.workdir / checkpoint.CHECKPOINT_FILE} "
                                               f"lacks {', '.join(missing) or 'its run record'}")
        try:
            frames = FrameSpool(self.eng.n, self.workdir / FRAMES_DIR, len(rec.frame_time),
                                sha256=state["frames_sha256"])
        except SpoolMismatch as exc:
            raise checkpoint.CorruptCheckpoint(f"the frames of checkpoint {self.workdir}: {exc}") from None
        try:
            rng = np.random.default_rng()
            rng.bit_generator.state = state["rng"]
            checkpoint.restore_engine(self.eng, state["engine"])  # last: changes nothing if it fails
        except (checkpoint.CorruptCheckpoint, TypeError, ValueError, KeyError) as exc:
            frames.close()
            raise checkpoint.CorruptCheckpoint(f"checkpoint {self.workdir / checkpoint.CHECKPOINT_FILE}: "
                                               f"{exc}") from None
        self.rng = rng
        self.rec = rec
        self.rec.resumed += 1
        self.rec.frames = frames
        for k in self.LOOP_STATE:
            setattr(self, k, state[k])
        self.wall_before = state["wall_time"]

    def save_checkpoint(self):
        self.rec.frames.flush()
        state = {k: getattr(self, k) for k in self.LOOP_STATE}
        state.update(cfg=self.cfg, engine=checkpoint.engine_state(self.eng), record=self.rec,
                     rng=self.rng.bit_generator.state, wall_time=self._wall(),
                     frames_sha256=self.rec.frames.digests())
        checkpoint.save(self.workdir, state)
        self.last_checkpoint = _time.perf_counter()

    def _status(self):
        """Where the discharge is, in one line: simulated time, particles and mass out, jams."""
        rec, eng = self.rec, self.eng
        out = len(rec.exit_time)
        mass = float(rec.mass[rec.exit_particle].sum()) * 1e3 if out else 0.0
        return (f"t = {eng.t - self.t_start:.2f} s after the plate's removal, {out} of {eng.n} "
                f"particles out ({mass:.1f} g), {len(rec.monitor.jam_time)} jams, {self._wall():.0f} s wall")

    def _wall(self):
        return self.wall_before + _time.perf_counter() - self.started

    # Stopping on a signal -------------------------------------------------------------------
    def _stop(self):
        """Save the state and raise RunStopped (the loop's answer to a stop request)."""
        saved = None
        if self.workdir is not None:
            self.save_checkpoint()
            saved = self.workdir / checkpoint.CHECKPOINT_FILE
        raise RunStopped(self.stop.signum, self.eng.t - self.t_start, saved, "discharge")

    # The loop -----------------------------------------------------------------------------
    def run(self) -> RunRecord:
        eng, cfg, rec = self.eng, self.cfg, self.rec
        monitor = rec.monitor
        jam, empty, out = cfg["jam"], cfg["empty"], cfg["output"]
        rules = DischargeRules(cfg, eng.n, monitor)
        steps = max(1, int(round(cfg["time"]["check_interval"] / eng.dt)))
        y_exit = -empty["exit_margin"]
        fps = out["frames_per_second"]
        every = out["checkpoint_interval"] if self.workdir is not None else None
        bar = _Progress(eng.n, self.show)
        bar.update(len(rec.exit_time), eng.t - self.t_start, eng.alive.size, len(monitor.jam_time))
        try:
            while True:
                if self.stop.signum is not None:
                    self._stop()
                if every is not None and _time.perf_counter() - self.last_checkpoint >= every:
                    self.save_checkpoint()
                    if not self.show:  # no bar (a pipe, a cluster job's log): one line instead
                        print(f"checkpoint: {self._status()}", file=sys.stderr, flush=True)
                eng.run(steps)
                t = eng.t - self.t_start
                a = eng.alive
                gone = a[eng.pos[a, 1] < y_exit]
                if gone.size:
                    rec.exit_time.extend([t] * gone.size)
                    rec.exit_particle.extend(eng.ids[gone].tolist())
                    eng.remove(gone)
                    monitor.exits(t)
                a = eng.alive
                bar.update(gone.size, t, a.size, len(monitor.jam_time))
                if fps > 0 and t >= self.next_frame - 1e-12:
                    _frame(rec, eng, t)
                    self.next_frame += 1.0 / fps
                while self.force_times and t >= self.force_times[0]:
                    self.force_times.pop(0)
                    if a.size:
                        rec.snapshots.append((t, "flow", contact_forces(eng), _positions(eng)))
                verdict = rules.after_check(
                    t, rec.exit_time, gone.size, a.size, float(eng.pos[a, 1].max()) if a.size else -math.inf,
                    lambda: outlet_rms_speed(eng.pos[a], eng.vel[a], jam["radius"]), rec.empty_time)
                if verdict.status is not None:
                    rec.status = verdict.status
                    if verdict.status == "emptied":
                        rec.empty_time = verdict.empty_time
                if verdict.jam_ends_run:
                    self._jam_snapshot(t)
                    self._census(t, -1)
                elif verdict.action == STOP and verdict.status == "jammed" and monitor.kick_time:
                    self._census(t, -1)  # after releases that freed nothing: did the last break it?
                if verdict.action == STOP:
                    break
                if verdict.action == RELEASE:
                    self._kick(t, a)
        finally:
            bar.close()
        return self._finish()

    def _jam_snapshot(self, t):
        eng, rec = self.eng, self.rec
        if rec.monitor.jam_is_new and self.jam_snapshots > 0:
            rec.snapshots.append((t, "jam", contact_forces(eng), _positions(eng)))
            self.jam_snapshots -= 1

    def _census(self, t, kick):
        """The arch over the outlet now (scene.arches), recorded before release ``kick``."""
        eng, rec = self.eng, self.rec
        if not rec.monitor.jam_time:
            return
        pos, radius = eng.by_id(eng.pos), eng.by_id(eng.radius)  # as the contacts name them
        arch = arches.arch_of_contacts(contact_forces(eng), pos, radius, eng.walls.segments,
                                       eng.walls.active, self.cfg["hopper"]["opening"])
        arches.record_census(rec, t, len(rec.monitor.jam_time) - 1, kick, arch, pos, radius)

    def _kick(self, t, a):
        """Release a stopped flow: a tap moves every particle, a kick those of ``jam.kick``."""
        eng, rec, monitor, jam = self.eng, self.rec, self.rec.monitor, self.cfg["jam"]
        self._jam_snapshot(t)
        self._census(t, len(monitor.kick_time))
        a = a[np.argsort(eng.ids[a])]  # by particle: the draws go to the same particles in any numbering
        moved = a
        if self.release.kind == "kick" and jam["kick"] == "outlet":
            moved = a[near_outlet(eng.pos[a], jam["radius"])]
        vel = eng.vel[moved]
        scale = self.release.energy_scale(eng.mass[a], eng.radius[a])
        done = self.release.apply(vel, eng.mass[moved], monitor.failed_kicks, self.rng, scale)
        eng.vel[moved] = vel
        eng.invalidate()
        rec.kick_speed.append(done.speed)
        rec.kick_impulse.append(done.impulse)
        rec.kick_energy.append(done.energy)
        rec.kick_energy_fraction.append(done.energy_fraction)
        monitor.kicked(t)

    def _finish(self) -> RunRecord:
        eng, rec = self.eng, self.rec
        rec.end_time = eng.t - self.t_start
        rec.steps = eng.step
        rec.wall_time = self._wall()
        # Particle-steps actually computed: every particle through the fill, then each until it left.
        discharge_steps = eng.step - self.fill_steps
        exit_steps = np.minimum(np.asarray(rec.exit_time) / eng.dt, discharge_steps)
        rec.particle_steps = float(eng.n * eng.step - np.sum(discharge_steps - exit_steps))
        rec.max_overlap = eng.max_overlap_seen
        rec.max_overlap_time = eng.max_overlap_time - self.t_start
        rec.max_overlap_position = eng.max_overlap_position
        rec.deep_contacts_max = eng.deep_contacts_max
        kernel = eng.time_kernel - self.fill_kernel
        rebuild = eng.time_rebuild - self.fill_rebuild
        rec.phase_seconds = {"settle": self.fill_wall, "kernel": kernel, "rebuild": rebuild,
                             "bookkeeping": rec.wall_time - self.fill_wall - kernel - rebuild}
        rec.rebuilds = {"settle": self.fill_rebuilds, "discharge": eng.rebuilds - self.fill_rebuilds,
                        "forced": eng.forced_rebuilds}
        return rec


def run_discharge(cfg, progress=None, workdir=None, resume=False) -> RunRecord:
    """Simulate one discharge of a resolved scene config (see ``Discharge``)."""
    with stop_on_signals() as stop:
        return Discharge(cfg, progress, workdir, resume, stop).run()
