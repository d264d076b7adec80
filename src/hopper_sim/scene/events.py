"""Jam, kick and end-of-flow rules (SPEC 4) as a small state machine fed after every check.

It sees only what an experimenter sees (when particles leave, how fast the rest moves) and says
what to do: nothing, kick, or end. Its record gives the flow intervals: each runs from a restart
(t = 0 or the kick after which particles left again) to the next jam, timed at its last exit.
"""

from __future__ import annotations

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
    """A flat-bottomed hopper (SPEC 4): the flow has ended at time t if at most ``trickle`` flow
    exits (``flow_exits``) fell in the last ``window`` s; the end of flow is then the last flow
    exit before that quiet stretch. Returns that time, or None while the flow goes on."""
    flow = flow_exits(exits, releases, wake)
    quiet_since = t - window
    before = flow[flow <= quiet_since]
    if before.size and flow.size - before.size <= trickle:
        return float(before[-1])
    return None
