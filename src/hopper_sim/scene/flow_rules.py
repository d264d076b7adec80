"""The flow rules of a discharge (docs/model.md#jam-rules), on what an experimenter sees and nothing else: when
particles leave, how many are left, where the top-most one is, how fast those at the outlet move.

- ``FlowMonitor``: jams and releases, a small state machine fed after every check. Its record
  gives the flow intervals: each runs from a restart (t = 0 or the release after which particles
  left again) to the next jam, timed at its last exit;
- ``flow_exits`` / ``flat_end_of_flow``: the flat-bottom end of flow, where the exits a release
  shakes loose are not flow;
- ``DischargeRules``: the verdict after each check (go on, release a jam, or stop with a status
  and an empty time), composing the two with the empty-time rules; ``scene.discharge`` runs the
  simulation and obeys it. The rules are tested on synthetic sequences, without a simulation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

CONTINUE, KICK, END = "continue", "kick", "end"


@dataclass
class FlowMonitor:
    window: float            # s without an exit before the flow may count as stopped
    speed: float             # m/s rms speed below which it has stopped
    max_failed_kicks: int    # kicks in a row that release nothing before the run ends
    jam_time: list = field(default_factory=list)
    jam_detected: list = field(default_factory=list)
    restart_time: list = field(default_factory=lambda: [0.0])
    kick_time: list = field(default_factory=list)
    kick_released: list = field(default_factory=list)
    last_exit: float | None = None
    failed_kicks: int = 0
    _last_event: float = 0.0
    _flowed: bool = False    # a particle left since the last restart

    def exits(self, t):
        """Particles left at time t."""
        if not self._flowed and self.kick_time:
            self.restart_time.append(self.kick_time[-1])
            self.kick_released[-1] = True
        self._flowed = True
        self.last_exit = t
        self._last_event = t
        self.failed_kicks = 0

    def check(self, t, rms_speed):
        """After a check at time t with no exits: CONTINUE, KICK (a stopped flow), or END."""
        if t - self._last_event < self.window or rms_speed > self.speed:
            return CONTINUE
        if self._flowed or not (self.jam_time or self.kick_time):
            # A new jam (or an outlet blocked from the start): timed at the flow's last exit.
            stop = self.last_exit if self.last_exit is not None else 0.0
            self.jam_time.append(max(stop, self.restart_time[-1]))
            self.jam_detected.append(t)
            self._flowed = False
        else:
            self.failed_kicks += 1
            if self.failed_kicks >= self.max_failed_kicks:
                return END
        return KICK

    def kicked(self, t):
        self.kick_time.append(t)
        self.kick_released.append(False)
        self._last_event = t

    @property
    def jam_is_new(self):
        """True right after check() recorded a new jam (for a force snapshot)."""
        return bool(self.jam_detected) and not self._flowed and self.failed_kicks == 0 and \
            (not self.kick_time or self.kick_time[-1] < self.jam_detected[-1])

    def end_of_flow(self, t_end):
        """A flat-bottomed hopper's flow ended at t_end: a stop there is the end, not a jam, and
        a kick that only released a trickle after it is no restart."""
        while self.jam_time and self.jam_time[-1] >= t_end:
            self.jam_time.pop()
            self.jam_detected.pop()
        while len(self.restart_time) > 1 and self.restart_time[-1] > t_end:
            self.restart_time.pop()


def flow_exits(exits, releases, wake):
    """The exits that are flow: those more than ``wake`` s after the last kick or tap before them
    (the few particles a release shakes loose at once are its doing, not the hopper's)."""
    exits = np.asarray(exits, float)
    releases = np.sort(np.asarray(releases, float))
    if releases.size == 0:
        return exits
    k = np.searchsorted(releases, exits, side="left") - 1  # the last release strictly before
    since = np.where(k >= 0, exits - releases[np.maximum(k, 0)], np.inf)
    return exits[since > wake]


def flat_end_of_flow(exits, releases, t, window, trickle, wake):
    """A flat-bottomed hopper (docs/model.md#empty-time): the flow has ended at time t if at most ``trickle`` flow
    exits (``flow_exits``) fell in the last ``window`` s; the end of flow is then the last flow
    exit before that quiet stretch. Returns that time, or None while the flow goes on."""
    flow = flow_exits(exits, releases, wake)
    quiet_since = t - window
    before = flow[flow <= quiet_since]
    if before.size and flow.size - before.size <= trickle:
        return float(before[-1])
    return None


GO_ON, RELEASE, STOP = "go on", "release", "stop"


def near_outlet(pos, radius):
    """Which of the particles at ``pos`` lie within ``radius`` of the outlet centre (0, 0)."""
    return np.hypot(pos[:, 0], pos[:, 1]) < radius


def outlet_rms_speed(pos, vel, radius) -> float:
    """The outlet probe: rms speed of the particles within ``radius`` of the outlet centre;
    0 when there are none."""
    near = near_outlet(pos, radius)
    return float(np.sqrt(np.mean(np.sum(vel[near] ** 2, axis=1)))) if near.any() else 0.0


@dataclass(frozen=True)
class Verdict:
    action: str                  # GO_ON, RELEASE or STOP
    status: str | None = None    # emptied, jammed, max_time; None: unchanged
    empty_time: float = math.nan  # with status emptied: the empty time
    jam_ends_run: bool = False   # a jam that ends the run (no release): snapshot it first


class DischargeRules:
    """The empty-time and jam rules of a resolved scene ``cfg`` for a fill of ``n`` particles,
    with its ``monitor`` (kept in the run record, so that a checkpoint carries it):

    - theta > 0: emptied at the first check with the top-most particle below the outlet; the run
      goes on ``AFTER_EMPTY`` s more (the last particles fall clear), or until none is left;
    - theta = 0, once at most ``empty.flat_residual_fraction`` of the fill is left: the flow
      has ended when ``flat_end_of_flow`` says so, or when ``jam.max_failed_kicks`` releases in a
      row freed nothing (the end is then the last flow exit);
    - ``time.max_time``: stop, censored; ``time.stop_after_fraction`` (if set): the same, once that
      fraction of the fill has left;
    - a stopped flow (``FlowMonitor.check``): release it, or with ``jam.release: none`` end the
      run at its first jam; ``max_failed_kicks`` failed releases in a row: a permanent jam.
    """

    AFTER_EMPTY = 1.0  # s a sloped hopper runs on after its empty time

    def __init__(self, cfg, n, monitor):
        empty, jam = cfg["empty"], cfg["jam"]
        self.flat = cfg["hopper"]["angle"] == 0.0
        self.n, self.monitor = n, monitor
        self.flat_fraction, self.flat_window = empty["flat_residual_fraction"], empty["flat_window"]
        self.flat_trickle, self.wake = empty["flat_trickle"], empty["release_wake"]
        self.max_time = cfg["time"]["max_time"]
        fraction = cfg["time"].get("stop_after_fraction")
        self.stop_exits = math.inf if fraction is None else math.ceil(fraction * n)
        self.releases = jam["release"] != "none"

    def after_check(self, t, exit_time, exits_now, left, top, outlet_rms, empty_time=math.nan) -> Verdict:
        """The verdict at time t: ``exit_time`` all exits so far (``exits_now`` of them at this
        check, already given to the monitor), ``left`` particles in the hopper with the top-most
        at height ``top`` (m, the outlet at 0), ``outlet_rms()`` the probe (called only when
        needed), ``empty_time`` as recorded so far (NaN until emptied)."""
        m = self.monitor
        if left == 0 or (not self.flat and top < 0.0):
            first = empty_time if not math.isnan(empty_time) else t  # the top-most is below the outlet
            done = left == 0 or t - first > self.AFTER_EMPTY
            return Verdict(STOP if done else GO_ON, "emptied", first)
        flat_end = self.flat and len(exit_time) > 0 and left <= self.flat_fraction * self.n
        if flat_end:
            end = flat_end_of_flow(exit_time, m.kick_time, t, self.flat_window, self.flat_trickle, self.wake)
            if end is not None:  # the end of flow: a trickle is not flow
                m.end_of_flow(end)
                return Verdict(STOP, "emptied", end)
        if t >= self.max_time or len(exit_time) >= self.stop_exits:
            return Verdict(STOP, "max_time")
        if exits_now:
            return Verdict(GO_ON)
        action = m.check(t, outlet_rms())
        if action == END:
            if not flat_end:
                return Verdict(STOP, "jammed")
            flow = flow_exits(exit_time, m.kick_time, self.wake)
            end = float(flow[-1]) if flow.size else float(exit_time[-1])
            m.end_of_flow(end)
            return Verdict(STOP, "emptied", end)
        if action == KICK:
            if not self.releases:
                return Verdict(STOP, "jammed", jam_ends_run=True)  # no release: the first jam ends it
            return Verdict(RELEASE)
        return Verdict(GO_ON)
