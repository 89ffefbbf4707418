"""Input guards: the controller's status bits, each RTDE sample, the estimator's excitation.

:func:`check_robot_status` maps the status bits to a fault; :class:`SampleGuard` checks each
sample's finiteness, spikes and timestamp; :class:`EstimatorGuard` the excitation.
"""

from __future__ import annotations

import math

import numpy as np

from ur_surface.drivers.base import (
    RobotMode,
    RobotState,
    RobotStatusBit,
    RuntimeState,
    SafetyBit,
)
from ur_surface.faults import FaultCode
from ur_surface.geometry import quat_wxyz_angle, quat_wxyz_from_rotvec
from ur_surface.safety._rotation import _quat_from_rotvec
from ur_surface.safety.limits import LimitsConfig

__all__ = ["EstimatorGuard", "SampleGuard", "check_robot_status"]


# --- robot status ---------------------------------------------------------------------------

_ESTOP_BITS = int(SafetyBit.SYSTEM_EMERGENCY_STOP | SafetyBit.ROBOT_EMERGENCY_STOP
                  | SafetyBit.EMERGENCY_STOP)
_PROTECTIVE_BIT = int(SafetyBit.PROTECTIVE_STOP)
_SAFEGUARD_BIT = int(SafetyBit.SAFEGUARD_STOP)
_SAFETY_FAULT_BITS = int(SafetyBit.VIOLATION | SafetyBit.FAULT | SafetyBit.STOPPED_DUE_TO_SAFETY)
_RUNNING = int(RobotMode.RUNNING)
_PLAYING = int(RuntimeState.PLAYING)
_PROGRAM_RUNNING = int(RobotStatusBit.PROGRAM_RUNNING)
# enum members as module constants (a module global is ~10 ns, ``FaultCode.NONE`` ~80 ns)
_NONE = FaultCode.NONE


def check_robot_status(state: RobotState) -> FaultCode:
    """Map the controller's status fields to a fault, most severe first.

    e-stop (system, robot or generic) > protective stop > safeguard stop > violation/fault/
    stopped-due-to-safety > robot_mode not RUNNING > program not running (``runtime_state`` not
    PLAYING or ``robot_status_bits`` without PROGRAM_RUNNING). Only meaningful while the control
    script is expected to run (the servo phases).
    """
    bits = state.safety_status_bits
    if bits & _ESTOP_BITS:
        return FaultCode.EMERGENCY_STOP
    if bits & _PROTECTIVE_BIT:
        return FaultCode.PROTECTIVE_STOP
    if bits & _SAFEGUARD_BIT:
        return FaultCode.SAFEGUARD_STOP
    if bits & _SAFETY_FAULT_BITS:
        return FaultCode.SAFETY_FAULT
    if state.robot_mode != _RUNNING:
        return FaultCode.ROBOT_NOT_RUNNING
    if state.runtime_state != _PLAYING or not (state.robot_status_bits & _PROGRAM_RUNNING):
        return FaultCode.PROGRAM_STOPPED
    return _NONE


# --- input guard ----------------------------------------------------------------------------


class SampleGuard:
    """Validate each RTDE sample: finiteness, spikes and an advancing controller timestamp.

    ``check(raw, valid_out)`` writes the sample the loop should use into ``valid_out``:

    - a good sample is copied through and becomes the new reference;
    - a bad one (NaN/inf, or a jump from the last valid sample above the ``spike_*`` thresholds)
      is replaced by the last valid sample
      (pose, speed, force, q, qd) -- never by zeros -- for at most ``hold_ticks`` consecutive
      ticks; the status fields (modes, bits) and a finite timestamp always come from ``raw``.
      On the ``hold_ticks + 1``-th bad tick in a row the check returns the fault;
    - a force reading above ``force_hard`` is never treated as a spike (it passes through so the
      force monitor stops the arm);
    - the timestamp must advance: ``stale_timestamp_ticks`` consecutive samples with the same
      timestamp is ``STALE_TIMESTAMP``; a timestamp going backwards is a fault at once;
    - the force must live: ``frozen_force_ticks`` consecutive good samples whose force/torque
      reading is bit-identical to the previous one while the timestamp advances is
      ``FROZEN_FORCE`` (a real F/T reading always carries noise; a frozen one behind a live
      clock means the sensor or the data stream froze).

    After a fault the guard keeps returning it (and holding) until :meth:`reset`.

    Per tick it converts the five vectors with ``ndarray.tolist()`` and works on Python floats:
    about 5x faster than NumPy calls on (6,) arrays; nothing else is allocated.
    """

    def __init__(self, limits: LimitsConfig) -> None:
        self._lim = limits
        # the spike thresholds squared (compared with squared distances: no sqrt per tick)
        self._spike_sq = tuple(x * x for x in (
            limits.force_hard, limits.spike_force, limits.spike_torque, limits.spike_speed,
            limits.spike_angular_speed, limits.spike_position))
        z6 = [0.0] * 6
        # last valid sample (lists of floats, never mutated in place)
        self._f, self._v, self._p, self._q, self._qd = z6, z6, z6, z6, z6
        self._ts = 0.0
        #: orientation ``(w, x, y, z)`` of the valid sample's TCP pose (the pose written into
        #: ``valid_out``), for :meth:`CommandLimiter.limit` (saves converting it twice a tick);
        #: read-only, a plain attribute (a property costs ~0.6 k instructions a read)
        self.quat = (1.0, 0.0, 0.0, 0.0)
        self._quat_new = self.quat  # orientation of the sample being checked (by _spike)
        self._held = False
        self._hold_count = 0
        self._hold_reason = _NONE
        self._stale_count = 0
        self._frozen_count = 0
        self._fault = _NONE
        self._n_held_total = 0

    @property
    def held(self) -> bool:
        """True if the sample written by the last :meth:`check` is the held last valid one."""
        return self._held

    @property
    def hold_reason(self) -> FaultCode:
        """What was wrong with the raw sample of the last check (``NONE`` if it was good)."""
        return self._hold_reason

    @property
    def held_total(self) -> int:
        """Samples held since :meth:`reset` (for the run summary)."""
        return self._n_held_total

    @property
    def fault(self) -> FaultCode:
        """The latched fault (``NONE`` until one occurs)."""
        return self._fault

    def reset(self, first_state: RobotState) -> FaultCode:
        """Start from ``first_state``.

        It must be finite; otherwise its fault is returned and the guard stays faulted (a
        start can not be held on a sample that never was valid).
        """
        self._held = False
        self._hold_count = 0
        self._hold_reason = _NONE
        self._stale_count = 0
        self._frozen_count = 0
        self._n_held_total = 0
        f, v, p, q, qd = _lists(first_state)
        self._fault = _nonfinite(f, v, p, q, qd, first_state.timestamp)
        if not self._fault:
            self._accept(f, v, p, q, qd, first_state.timestamp)
        return self._fault

    def check(self, raw: RobotState, valid_out: RobotState) -> FaultCode:
        """Validate ``raw`` and write the sample to use into ``valid_out`` (may be ``raw``)."""
        if self._fault:
            self._hold_into(raw, valid_out)
            return self._fault
        f, v, p = raw.tcp_force_base.tolist(), raw.tcp_speed_base.tolist(), (
            raw.tcp_pose_base.tolist())
        q, qd = raw.q.tolist(), raw.qd.tolist()  # (_lists, without the call)
        ts = raw.timestamp
        reason = _nonfinite(f, v, p, q, qd, ts) or self._spike(f, v, p)
        if not reason:
            if ts > self._ts:  # the usual case: advancing (then the force must live)
                self._stale_count = 0
                if f != self._f:  # a live reading: _frozen's usual case, without the call
                    self._frozen_count = 0
                else:
                    reason = self._frozen(f)
            else:
                reason = self._timestamp(ts)
            if reason:
                self._fault = reason
                self._hold_into(raw, valid_out)
                return reason
            self._held = False
            self._hold_count = 0
            self._hold_reason = _NONE
            self._f, self._v, self._p, self._q, self._qd = f, v, p, q, qd  # (_accept, inline)
            self._ts = ts
            self.quat = self._quat_new
            if valid_out is not raw:
                valid_out.copy_from(raw)
            return _NONE
        self._hold_reason = reason
        self._hold_into(raw, valid_out)
        self._hold_count += 1
        self._n_held_total += 1
        if self._hold_count > self._lim.hold_ticks:
            self._fault = reason
            return reason
        # a held tick must still show a live stream: a repeated timestamp counts as stale
        if math.isfinite(ts):
            code = self._timestamp(ts)
            if code:
                self._fault = code
                return code
        return _NONE

    # steps ------------------------------------------------------------------------------
    def _accept(self, f, v, p, q, qd, ts, quat=None) -> None:
        self._f, self._v, self._p, self._q, self._qd = f, v, p, q, qd
        self._ts = ts
        self.quat = _quat_from_rotvec(p) if quat is None else quat

    def _hold_into(self, raw: RobotState, valid_out: RobotState) -> None:
        """``valid_out`` := last valid vectors + raw status fields (+ raw timestamp if finite)."""
        self._held = True
        ts = raw.timestamp
        valid_out.timestamp = ts if math.isfinite(ts) else self._ts
        valid_out.tcp_force_base[:] = self._f
        valid_out.tcp_speed_base[:] = self._v
        valid_out.tcp_pose_base[:] = self._p
        valid_out.q[:] = self._q
        valid_out.qd[:] = self._qd
        if valid_out is not raw:
            valid_out.robot_mode = raw.robot_mode
            valid_out.safety_status_bits = raw.safety_status_bits
            valid_out.runtime_state = raw.runtime_state
            valid_out.robot_status_bits = raw.robot_status_bits

    def _spike(self, f, v, p) -> FaultCode:
        # Compared with the last valid sample, whatever its age: a jump that persists is held
        # for hold_ticks, then a fault (within 5 ticks the arm moves < 3 mm at max_tcp_speed,
        # far below spike_position; a real force rise above force_hard is passed through).
        # Squared distances against squared thresholds (the sample is finite here).
        hard, s_force, s_torque, s_speed, s_ang, s_pos = self._spike_sq
        a0, a1, a2, a3, a4, a5 = f
        b0, b1, b2, b3, b4, b5 = self._f
        d0, d1, d2, d3, d4, d5 = a0 - b0, a1 - b1, a2 - b2, a3 - b3, a4 - b4, a5 - b5
        if (a0 * a0 + a1 * a1 + a2 * a2 <= hard
                and (d0 * d0 + d1 * d1 + d2 * d2 > s_force
                     or d3 * d3 + d4 * d4 + d5 * d5 > s_torque)):
            return FaultCode.SPIKE_FORCE
        a0, a1, a2, a3, a4, a5 = v
        b0, b1, b2, b3, b4, b5 = self._v
        d0, d1, d2, d3, d4, d5 = a0 - b0, a1 - b1, a2 - b2, a3 - b3, a4 - b4, a5 - b5
        if d0 * d0 + d1 * d1 + d2 * d2 > s_speed or d3 * d3 + d4 * d4 + d5 * d5 > s_ang:
            return FaultCode.SPIKE_SPEED
        lp = self._p
        d0, d1, d2 = p[0] - lp[0], p[1] - lp[1], p[2] - lp[2]
        if d0 * d0 + d1 * d1 + d2 * d2 > s_pos:
            return FaultCode.SPIKE_POSE
        self._quat_new = q_new = quat_wxyz_from_rotvec(p[3], p[4], p[5])  # kept for _accept
        if not quat_wxyz_angle(self.quat, q_new) <= self._lim.spike_rotation:
            return FaultCode.SPIKE_POSE
        return _NONE

    def _frozen(self, f) -> FaultCode:
        # a good sample with an advancing timestamp whose force equals the last valid one
        # exactly; reset by any change
        if f != self._f:
            self._frozen_count = 0
            return _NONE
        self._frozen_count += 1
        n = self._lim.frozen_force_ticks
        if n and self._frozen_count >= n:
            return FaultCode.FROZEN_FORCE
        return _NONE

    def _timestamp(self, ts: float) -> FaultCode:
        last = self._ts
        if ts > last:
            self._stale_count = 0
            return _NONE
        if ts < last:
            return FaultCode.TIMESTAMP_BACKWARDS
        self._stale_count += 1
        if self._stale_count >= self._lim.stale_timestamp_ticks:
            return FaultCode.STALE_TIMESTAMP
        return _NONE


def _lists(s: RobotState):
    return (s.tcp_force_base.tolist(), s.tcp_speed_base.tolist(), s.tcp_pose_base.tolist(),
            s.q.tolist(), s.qd.tolist())


def _nonfinite(f, v, p, q, qd, ts) -> FaultCode:
    # a sum is NaN/inf iff an element is (or finite elements overflow past 1e308: also bad);
    # one sum of everything first (the usual case), then which one
    if math.isfinite(sum(f) + sum(v) + sum(p) + sum(q) + sum(qd) + ts):
        return _NONE
    if not math.isfinite(sum(f)):
        return FaultCode.NONFINITE_FORCE
    if not math.isfinite(sum(v)):
        return FaultCode.NONFINITE_SPEED
    if not math.isfinite(sum(p)):
        return FaultCode.NONFINITE_POSE
    if not math.isfinite(sum(q) + sum(qd)):
        return FaultCode.NONFINITE_JOINTS
    if not math.isfinite(ts):
        return FaultCode.NONFINITE_TIMESTAMP
    return _NONE  # each part is finite; only their total overflowed


# --- estimator guard ------------------------------------------------------------------------


class EstimatorGuard:
    """No estimator update without excitation.

    The contact-point speed (eq. 2) must be finite and at least ``min_excitation_speed``
    [m/s]; otherwise the loop keeps the last estimate.

    ``check(v)`` -> True when the update may run. :attr:`skipped` counts consecutive refusals
    (for the status line and the log).
    """

    def __init__(self, limits: LimitsConfig) -> None:
        self._min_sq = limits.min_excitation_speed ** 2
        self.skipped = 0

    def check(self, contact_velocity_base: np.ndarray) -> bool:
        """True when the estimator may update on ``contact_velocity_base`` (3,) [m/s]."""
        x, y, z = contact_velocity_base.tolist()
        s = x * x + y * y + z * z
        if math.isfinite(s) and s >= self._min_sq:
            self.skipped = 0
            return True
        self.skipped += 1
        return False
