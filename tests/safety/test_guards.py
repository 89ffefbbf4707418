"""ur_surface.safety.guards: the robot's status bits and the sample guard (holds, spikes, stale and
frozen streams), against hand-made samples; the estimator guard.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.safety._support import (
    PERIOD,
    START_POSE,
    Stream,
    make_state,
)
from ur_surface.drivers.base import RobotMode, RobotState, RobotStatusBit, RuntimeState, SafetyBit
from ur_surface.faults import FaultCode
from ur_surface.safety import (
    EstimatorGuard,
    LimitsConfig,
    SampleGuard,
    check_robot_status,
)


@pytest.mark.parametrize(
    ("bits", "expected"),
    [
        (SafetyBit.NORMAL, FaultCode.NONE),
        (SafetyBit.NORMAL | SafetyBit.REDUCED, FaultCode.NONE),
        (SafetyBit.PROTECTIVE_STOP, FaultCode.PROTECTIVE_STOP),
        (SafetyBit.SAFEGUARD_STOP, FaultCode.SAFEGUARD_STOP),
        (SafetyBit.EMERGENCY_STOP, FaultCode.EMERGENCY_STOP),
        (SafetyBit.ROBOT_EMERGENCY_STOP, FaultCode.EMERGENCY_STOP),
        (SafetyBit.SYSTEM_EMERGENCY_STOP, FaultCode.EMERGENCY_STOP),
        (SafetyBit.VIOLATION, FaultCode.SAFETY_FAULT),
        (SafetyBit.FAULT, FaultCode.SAFETY_FAULT),
        (SafetyBit.STOPPED_DUE_TO_SAFETY, FaultCode.SAFETY_FAULT),
        # most severe first
        (SafetyBit.PROTECTIVE_STOP | SafetyBit.EMERGENCY_STOP, FaultCode.EMERGENCY_STOP),
        (SafetyBit.SAFEGUARD_STOP | SafetyBit.PROTECTIVE_STOP, FaultCode.PROTECTIVE_STOP),
    ],
)
def test_safety_bits(bits, expected):
    s = make_state()
    s.safety_status_bits = int(bits)
    assert check_robot_status(s) is expected


def test_robot_mode_and_program_state():
    s = make_state()
    assert check_robot_status(s) is FaultCode.NONE
    s.robot_mode = int(RobotMode.IDLE)
    assert check_robot_status(s) is FaultCode.ROBOT_NOT_RUNNING
    s.robot_mode = int(RobotMode.RUNNING)
    s.runtime_state = int(RuntimeState.PAUSED)
    assert check_robot_status(s) is FaultCode.PROGRAM_STOPPED
    s.runtime_state = int(RuntimeState.PLAYING)
    s.robot_status_bits = int(RobotStatusBit.POWER_ON)  # program-running bit cleared
    assert check_robot_status(s) is FaultCode.PROGRAM_STOPPED
    s.safety_status_bits = int(SafetyBit.PROTECTIVE_STOP)  # the safety bit is reported first
    assert check_robot_status(s) is FaultCode.PROTECTIVE_STOP


def test_good_samples_pass_through():
    st = Stream()
    for i in range(10):
        force = st.raw.tcp_force_base.copy()
        force[2] += 0.1 * i
        assert st.step(tcp_force_base=force) is FaultCode.NONE
        assert not st.guard.held
        np.testing.assert_array_equal(st.out.tcp_force_base, force)
        assert st.out.timestamp == st.raw.timestamp


@pytest.mark.parametrize(
    ("name", "index", "value", "code"),
    [
        ("tcp_force_base", 2, float("nan"), FaultCode.NONFINITE_FORCE),
        ("tcp_force_base", 4, float("inf"), FaultCode.NONFINITE_FORCE),
        ("tcp_speed_base", 0, float("nan"), FaultCode.NONFINITE_SPEED),
        ("tcp_speed_base", 5, -float("inf"), FaultCode.NONFINITE_SPEED),
        ("tcp_pose_base", 1, float("nan"), FaultCode.NONFINITE_POSE),
        ("tcp_pose_base", 3, float("inf"), FaultCode.NONFINITE_POSE),
        ("q", 3, float("nan"), FaultCode.NONFINITE_JOINTS),
        ("tcp_force_base", 2, 10.0 + 45.0, None),  # spike below force_hard: held
        ("tcp_speed_base", 1, 0.9, FaultCode.SPIKE_SPEED),
        ("tcp_pose_base", 0, 0.45, FaultCode.SPIKE_POSE),
    ],
)
def test_bad_sample_is_held_for_hold_ticks_then_faults(name, index, value, code):
    lim = LimitsConfig(hold_ticks=3, force_hard=60.0, force_soft=50.0)
    st = Stream(lim)
    good = RobotState()
    good.copy_from(st.raw)
    bad = getattr(st.raw, name).copy()
    bad[index] = value
    code = code or FaultCode.SPIKE_FORCE
    for _ in range(lim.hold_ticks):
        assert st.step(**{name: bad}) is FaultCode.NONE
        assert st.guard.held
        assert st.guard.hold_reason is code
        # replaced by the last valid sample, never by zeros
        np.testing.assert_array_equal(getattr(st.out, name), getattr(good, name))
        np.testing.assert_array_equal(st.out.tcp_force_base, good.tcp_force_base)
        assert st.out.timestamp == st.raw.timestamp  # the live timestamp
    assert st.step(**{name: bad}) is code
    # latched: even a good sample does not clear it
    assert st.step(**{name: getattr(good, name)}) is code
    assert st.guard.fault is code
    np.testing.assert_array_equal(st.out.tcp_force_base, good.tcp_force_base)


def test_hold_recovers_when_the_signal_returns():
    st = Stream(LimitsConfig(hold_ticks=2))
    nan_force = st.raw.tcp_force_base.copy()
    nan_force[0] = float("nan")
    good_force = st.raw.tcp_force_base.copy()
    for _ in range(5):  # alternate: never more than 2 bad in a row
        assert st.step(tcp_force_base=nan_force) is FaultCode.NONE
        assert st.step(tcp_force_base=nan_force) is FaultCode.NONE
        assert st.step(tcp_force_base=good_force) is FaultCode.NONE
        assert not st.guard.held
    assert st.guard.held_total == 10


def test_hold_ticks_zero_faults_on_the_first_bad_sample():
    st = Stream(LimitsConfig(hold_ticks=0))
    f = st.raw.tcp_force_base.copy()
    f[2] = float("nan")
    assert st.step(tcp_force_base=f) is FaultCode.NONFINITE_FORCE


def test_force_above_hard_limit_is_never_hidden_as_a_spike():
    lim = LimitsConfig()
    st = Stream(lim)
    f = st.raw.tcp_force_base.copy()
    f[2] = lim.force_hard + 20.0  # a jump of > spike_force, and above force_hard
    assert st.step(tcp_force_base=f) is FaultCode.NONE
    assert not st.guard.held
    np.testing.assert_array_equal(st.out.tcp_force_base, f)


def test_a_jump_that_persists_is_a_fault_not_a_new_level():
    lim = LimitsConfig(hold_ticks=4)
    st = Stream(lim)
    f = st.raw.tcp_force_base.copy()
    f[2] -= lim.spike_force + 1.0  # a sudden drop through zero: not trusted as a new level
    codes = [st.step(tcp_force_base=f) for _ in range(lim.hold_ticks + 1)]
    assert codes == [FaultCode.NONE] * lim.hold_ticks + [FaultCode.SPIKE_FORCE]


def test_orientation_spike_uses_the_rotation_angle_not_the_rotvec():
    st = Stream()
    pose = st.raw.tcp_pose_base.copy()
    # (pi, 0, 0) and (-pi, 0, 0) are the same rotation: no spike
    pose[3] = -math.pi
    assert st.step(tcp_pose_base=pose) is FaultCode.NONE
    assert not st.guard.held
    pose[4] = 0.3  # a real 0.3 rad turn
    assert st.step(tcp_pose_base=pose) is FaultCode.NONE
    assert st.guard.hold_reason is FaultCode.SPIKE_POSE


def test_stale_timestamp():
    lim = LimitsConfig(stale_timestamp_ticks=4)
    st = Stream(lim)
    st.step()
    for _ in range(lim.stale_timestamp_ticks - 1):
        assert st.guard.check(st.raw, st.out) is FaultCode.NONE  # timestamp not advanced
    assert st.guard.check(st.raw, st.out) is FaultCode.STALE_TIMESTAMP
    assert st.step() is FaultCode.STALE_TIMESTAMP  # latched


def test_stale_counter_resets_when_the_stream_moves_again():
    st = Stream(LimitsConfig(stale_timestamp_ticks=3))
    for _ in range(10):
        assert st.guard.check(st.raw, st.out) is FaultCode.NONE
        assert st.guard.check(st.raw, st.out) is FaultCode.NONE
        assert st.step() is FaultCode.NONE


def test_stale_timestamp_counts_during_a_hold():
    st = Stream(LimitsConfig(stale_timestamp_ticks=2, hold_ticks=10))
    st.raw.tcp_force_base[0] = float("nan")
    assert st.guard.check(st.raw, st.out) is FaultCode.NONE
    assert st.guard.check(st.raw, st.out) is FaultCode.STALE_TIMESTAMP


def test_frozen_force_reading_behind_a_live_clock():
    lim = LimitsConfig(frozen_force_ticks=5)
    st = Stream(lim)
    frozen = st.raw.tcp_force_base.copy()
    codes = [st.step(tcp_force_base=frozen) for _ in range(lim.frozen_force_ticks)]
    assert codes == [FaultCode.NONE] * (lim.frozen_force_ticks - 1) + [FaultCode.FROZEN_FORCE]
    assert st.step(tcp_force_base=frozen + 0.01) is FaultCode.FROZEN_FORCE  # latched


def test_frozen_force_counter_resets_on_any_change_and_can_be_off():
    rng = np.random.default_rng(3)
    st = Stream(LimitsConfig(frozen_force_ticks=3))
    f = st.raw.tcp_force_base.copy()
    for _ in range(20):  # two identical readings in a row, then a new one: never a fault
        assert st.step(tcp_force_base=f) is FaultCode.NONE
        assert st.step(tcp_force_base=f) is FaultCode.NONE
        f = f + rng.normal(0.0, 0.3, 6)
        assert st.step(tcp_force_base=f) is FaultCode.NONE
    off = Stream(LimitsConfig(frozen_force_ticks=0))
    assert all(off.step() is FaultCode.NONE for _ in range(200))


def test_timestamp_backwards_faults_at_once():
    st = Stream()
    st.step()
    st.raw.timestamp -= 1.0
    assert st.guard.check(st.raw, st.out) is FaultCode.TIMESTAMP_BACKWARDS


def test_nonfinite_timestamp():
    st = Stream(LimitsConfig(hold_ticks=1))
    st.raw.timestamp = float("nan")
    assert st.guard.check(st.raw, st.out) is FaultCode.NONE
    assert st.guard.held and math.isfinite(st.out.timestamp)
    assert st.guard.check(st.raw, st.out) is FaultCode.NONFINITE_TIMESTAMP


def test_status_fields_come_from_the_raw_sample_while_held():
    st = Stream()
    st.raw.tcp_force_base[0] = float("nan")
    st.raw.safety_status_bits = int(SafetyBit.PROTECTIVE_STOP)
    st.raw.runtime_state = int(RuntimeState.PAUSED)
    st.step()
    assert st.guard.held
    assert st.out.safety_status_bits == int(SafetyBit.PROTECTIVE_STOP)
    assert st.out.runtime_state == int(RuntimeState.PAUSED)
    assert check_robot_status(st.out) is FaultCode.PROTECTIVE_STOP


def test_in_place_check_holds_into_the_raw_record():
    st = Stream()
    good = st.raw.tcp_force_base.copy()
    st.raw.timestamp += PERIOD
    st.raw.tcp_force_base[1] = float("inf")
    assert st.guard.check(st.raw, st.raw) is FaultCode.NONE
    np.testing.assert_array_equal(st.raw.tcp_force_base, good)


def test_reset_rejects_a_nonfinite_first_sample_and_clears_a_fault():
    guard = SampleGuard(LimitsConfig())
    s = make_state()
    s.tcp_pose_base[2] = float("nan")
    assert guard.reset(s) is FaultCode.NONFINITE_POSE
    s.timestamp += PERIOD
    assert guard.check(s, RobotState()) is FaultCode.NONFINITE_POSE
    s.tcp_pose_base[:] = START_POSE
    assert guard.reset(s) is FaultCode.NONE
    s.timestamp += PERIOD
    assert guard.check(s, RobotState()) is FaultCode.NONE


def test_estimator_guard():
    eg = EstimatorGuard(LimitsConfig(min_excitation_speed=0.005))
    assert eg.check(np.array([0.01, 0.0, 0.0]))
    assert not eg.check(np.array([0.001, 0.001, 0.0]))
    assert not eg.check(np.array([float("nan"), 0.0, 0.0]))
    assert eg.skipped == 2
    assert eg.check(np.array([0.0, 0.0, 0.006]))
    assert eg.skipped == 0
