"""Injected faults: a time-ordered schedule the world applies while it steps.

Kinds (:data:`ur_surface_sim.params.FAULT_KINDS`), what they do to the arm they hit, and what a
client
sees at the driver boundary:

=================  ===========================================================================
protective_stop    arm decelerates and holds; safety_mode 3, safety bit PROTECTIVE_STOP,
                   runtime_state PAUSED; servoL refused (False). Latched.
emergency_stop     robot e-stop: safety_mode 7, bits ROBOT_EMERGENCY_STOP | EMERGENCY_STOP,
                   robot_mode POWER_OFF, runtime_state STOPPED. Latched.
safeguard_stop     safety_mode 5, bit SAFEGUARD_STOP, runtime PAUSED; after ``duration`` (> 0)
                   the safety bits return to normal but the program stays paused.
program_stopped    runtime_state STOPPED, PROGRAM_RUNNING bit cleared; safety normal.
connection_lost    the link drops: every driver call raises ConnectionLostError (the fake
                   controller closes its sockets); the arm keeps executing its last command
                   until its watchdog (if armed) stops the program. Latched.
timestamp_stall    the reported state freezes (same package repeated, timestamp included) for
                   ``duration`` (0: latched).
nan / inf          component ``axis`` (-1: all six) of ``signal`` reads NaN / +inf for
                   ``duration`` (0: one sample).
spike              ``magnitude`` is added to that component for ``duration`` (0: one sample).
freeze             that component keeps the value it had when the fault started (a frozen
                   sensor) for ``duration`` (0: latched).
delay              the reported state is ``magnitude`` seconds old for ``duration`` (0:
                   latched); bounded by the history length (:data:`HISTORY_SECONDS`). The
                   history is recorded only once a delay is scheduled (:meth:`FaultSchedule.
                   prepare`): a delay injected at run time (``World.inject``) with less
                   history than ``magnitude`` replays the oldest recorded state, i.e. the
                   reported state freezes until the history is long enough.
speed_slider       the teach pendant's speed slider moves to ``magnitude`` (0..1): the
                   program's motions slow down, ``speed_scaling`` reads it. Latched (a
                   setting, not a fault: it rides on the schedule to be injectable).
push               a hand pushes the tool: a force of ``magnitude`` [N] along axis ``axis``
                   (0..2: x, y, z) of the flange frame, at the tool tip, for ``duration`` (0:
                   latched); it adds to the contact wrench the F/T sensor reads (the arm is
                   position controlled: it does not give way, except in force mode).
=================  ===========================================================================

Signals map to RTDE fields: force -> actual_TCP_force, speed -> actual_TCP_speed, pose ->
actual_TCP_pose, q -> actual_q, qd -> actual_qd. Corruption hits only the *reported* record,
never the world's truth: the physics keeps running on correct values.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ur_surface_sim.params import FAULT_KINDS, FAULT_SIGNALS, FaultParams
from ur_surface_sim.plant import ArmState, SimArm

#: Longest delay the history can replay [s] (at 500 Hz).
HISTORY_SECONDS = 2.0
HISTORY_LEN = 1024

SIGNAL_FIELDS = {
    "force": "actual_TCP_force",
    "speed": "actual_TCP_speed",
    "pose": "actual_TCP_pose",
    "q": "actual_q",
    "qd": "actual_qd",
}


def check_fault(f: FaultParams, robot_names: Iterable[str]) -> None:
    """ValueError naming the problem when a fault cannot be applied."""
    names = list(robot_names)
    if f.kind not in FAULT_KINDS:
        raise ValueError(f"sim.faults: unknown kind {f.kind!r} (expected one of {FAULT_KINDS})")
    if f.robot not in names:
        raise ValueError(f"sim.faults: unknown robot {f.robot!r} (have {names})")
    if f.kind in _CORRUPTIONS and f.signal not in FAULT_SIGNALS:
        raise ValueError(f"sim.faults: unknown signal {f.signal!r} (expected {FAULT_SIGNALS})")
    if not -1 <= f.axis <= 5:
        raise ValueError(f"sim.faults: axis must be -1..5, got {f.axis}")
    if f.kind == "speed_slider" and not 0.0 <= f.magnitude <= 1.0:
        raise ValueError(f"sim.faults: speed_slider magnitude must be in 0..1, got {f.magnitude}")
    if f.kind == "push" and f.axis not in (0, 1, 2):
        raise ValueError(f"sim.faults: push axis must be 0, 1 or 2 (flange x, y, z), got {f.axis}")
    if f.kind == "delay" and not 0.0 < f.magnitude <= HISTORY_SECONDS:
        raise ValueError(f"sim.faults: delay magnitude must be in (0, {HISTORY_SECONDS}] s")


_CORRUPTIONS = ("nan", "inf", "spike", "freeze")


@dataclass
class _Corruption:
    start: int  # index range in ArmState.vec
    stop: int
    kind: str
    magnitude: float
    t_end: float  # corrupt while t < t_end; one-shot faults use -inf after the first sample
    one_shot: bool
    held: np.ndarray | None = None  # freeze: the value held


class LinkFaults:
    """Link-level state of one arm as a client sees it: connection, stalls, delays, corruption.

    The world calls :meth:`publish` every step to turn the arm's truth record into the
    reported record (:attr:`SimArm.reported`).
    """

    def __init__(self) -> None:
        self.connection_lost = False
        self.stall_until = -math.inf  #: reported state frozen while t < this
        self.delay = 0.0  #: [s]
        self.delay_until = -math.inf
        self.corruptions: list[_Corruption] = []
        self._hist = np.zeros((HISTORY_LEN, ArmState.SIZE))
        self._hist_i = 0
        self._hist_n = 0
        #: keep a history of states (needed by delay faults; switched on when one is scheduled)
        self.record_history = False

    def publish(self, t: float, dt: float, truth: ArmState, reported: ArmState) -> None:
        if self.record_history:
            i_now = self._hist_i
            self._hist[i_now] = truth.vec
            self._hist_i = (i_now + 1) % HISTORY_LEN
            self._hist_n = min(self._hist_n + 1, HISTORY_LEN)
        if t < self.stall_until:
            return
        if t < self.delay_until and dt > 0.0 and self._hist_n > 0:
            k = min(round(self.delay / dt), self._hist_n - 1)
            reported.vec[:] = self._hist[(self._hist_i - 1 - k) % HISTORY_LEN]
        else:
            reported.vec[:] = truth.vec
        if self.corruptions:
            self._corrupt(t, reported.vec)

    def _corrupt(self, t: float, vec: np.ndarray) -> None:
        keep = []
        for c in self.corruptions:
            seg = vec[c.start : c.stop]
            if c.kind == "nan":
                seg[:] = np.nan
            elif c.kind == "inf":
                seg[:] = np.inf
            elif c.kind == "freeze":
                if c.held is None:
                    c.held = seg.copy()
                seg[:] = c.held
            else:
                seg += c.magnitude
            if not c.one_shot and t + 1e-12 < c.t_end:
                keep.append(c)
        self.corruptions = keep


class FaultSchedule:
    """Faults ordered by start time; :meth:`step` applies those that are due."""

    def __init__(self, faults: Iterable[FaultParams], robot_names: Iterable[str]) -> None:
        self.robot_names = list(robot_names)
        self.pending: list[FaultParams] = []
        self.fired: list[tuple[float, FaultParams]] = []  #: (world time, fault) applied
        self._releases: list[tuple[float, str]] = []  # (t, robot) safeguard releases
        for f in faults:
            self.add(f)

    def add(self, fault: FaultParams) -> None:
        """Schedule one more fault (checked now)."""
        check_fault(fault, self.robot_names)
        self.pending.append(fault)
        self.pending.sort(key=lambda f: f.t)

    @property
    def next_time(self) -> float:
        """Start time of the next pending fault or release (inf when none)."""
        t = self.pending[0].t if self.pending else math.inf
        if self._releases:
            t = min(t, min(r[0] for r in self._releases))
        return t

    def prepare(self, links: dict[str, LinkFaults]) -> None:
        """Switch on the state history of every robot a pending delay fault will hit."""
        for f in self.pending:
            if f.kind == "delay":
                links[f.robot].record_history = True

    def step(self, t: float, arms: dict[str, SimArm], links: dict[str, LinkFaults]) -> None:
        """Apply every fault with start time <= ``t`` (call after the arms moved)."""
        if self._releases:
            due = [r for r in self._releases if r[0] <= t]
            for r in due:
                arms[r[1]].release_safeguard()
                self._releases.remove(r)
        while self.pending and self.pending[0].t <= t + 1e-12:
            f = self.pending.pop(0)
            self.fired.append((t, f))
            apply_fault(f, t, arms[f.robot], links[f.robot], self._releases)


def apply_fault(
    f: FaultParams,
    t: float,
    arm: SimArm,
    link: LinkFaults,
    releases: list[tuple[float, str]] | None = None,
) -> None:
    """Apply one fault to ``arm`` / its ``link`` now (world time ``t``)."""
    latched_end = math.inf if f.duration <= 0.0 else t + f.duration
    k = f.kind
    if k == "protective_stop":
        arm.protective_stop("injected protective stop")
    elif k == "emergency_stop":
        arm.emergency_stop("injected emergency stop")
    elif k == "safeguard_stop":
        arm.safeguard_stop("injected safeguard stop")
        if f.duration > 0.0 and releases is not None:
            releases.append((t + f.duration, arm.name))
    elif k == "program_stopped":
        arm.stop_program("injected: program stopped")
    elif k == "connection_lost":
        link.connection_lost = True
    elif k == "timestamp_stall":
        link.stall_until = latched_end
    elif k == "delay":
        link.delay = f.magnitude
        link.delay_until = latched_end
    elif k == "speed_slider":
        arm.set_speed_slider(f.magnitude)
    elif k == "push":
        force = np.zeros(3)
        force[f.axis] = f.magnitude
        arm.push(force, latched_end)
    elif k in _CORRUPTIONS:
        s = ArmState.SLICES[SIGNAL_FIELDS[f.signal]]
        start, stop = (s.start, s.stop) if f.axis < 0 else (s.start + f.axis, s.start + f.axis + 1)
        one_shot = f.duration <= 0.0 and k != "freeze"
        link.corruptions.append(_Corruption(start, stop, k, f.magnitude, latched_end, one_shot))
    else:  # pragma: no cover - check_fault rejects unknown kinds
        raise ValueError(f"unknown fault kind {k!r}")
