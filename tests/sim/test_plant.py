"""ur_surface_sim.plant.SimArm: servoL lag like the lookahead filter, consistent joints and TCP,
faults.

The arm is stepped on its own (no world): ``step_motion(dt)`` then its working arrays.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ur_surface.drivers.base import RuntimeState, SafetyBit
from ur_surface.robot_models import UR_MODELS
from ur_surface_sim.kinematics import Ur5eKinematics
from ur_surface_sim.params import FOLLOWER_DEFAULT, HOME_Q, PlantParams
from ur_surface_sim.plant import Motion, SimArm

DT = 0.002


def make_arm(**plant: object) -> SimArm:
    return SimArm(FOLLOWER_DEFAULT, PlantParams(**plant))


def run(arm: SimArm, seconds: float, target: np.ndarray | None = None,
        lookahead: float = 0.1, gain: float = 300.0) -> None:
    for _ in range(round(seconds / DT)):
        if target is not None:
            arm.servo_l(target, lookahead, gain)
        arm.step_motion(DT)


def two_lag_step(t: float, T: float) -> float:
    """Step response of two cascaded first-order lags of T/2 each."""
    x = t / (T / 2)
    return 1.0 - (1.0 + x) * math.exp(-x)


@pytest.mark.parametrize(("lookahead", "gain"), [(0.1, 300.0), (0.03, 1000.0), (0.2, 100.0)])
def test_servo_step_response_is_the_lookahead_lag(lookahead: float, gain: float) -> None:
    arm = make_arm()
    T = 1.0 * lookahead + 2.0 / gain  # PlantParams defaults: lookahead_factor 1, gain_factor 2
    start = arm.tcp_pose_base.copy()
    target = start.copy()
    target[1] += 0.004
    t = 0.0
    for _ in range(round(3 * T / DT)):
        arm.servo_l(target, lookahead, gain)
        arm.step_motion(DT)
        t += DT
        progress = (arm.tcp_pose_base[1] - start[1]) / 0.004
        assert progress == pytest.approx(two_lag_step(t, T), abs=0.03)
    np.testing.assert_allclose(arm.tcp_pose_base[[0, 2]], start[[0, 2]], atol=2e-5)  # straight


def test_ramp_is_tracked_one_lag_time_behind() -> None:
    for lookahead, gain in ((0.1, 300.0), (0.03, 2000.0)):
        arm = make_arm()
        T = lookahead + 2.0 / gain
        target = arm.tcp_pose_base.copy()
        v = 0.01  # [m/s] along base x
        for _ in range(round(1.5 / DT)):
            target[0] += v * DT
            arm.servo_l(target, lookahead, gain)
            arm.step_motion(DT)
        lag = target[0] - arm.tcp_pose_base[0]
        assert lag == pytest.approx(v * (T - DT), rel=0.02)  # the discrete lags: ~T - dt
        assert arm.tcp_speed_base[0] == pytest.approx(v, rel=1e-3)


def test_joints_pose_and_speed_are_consistent() -> None:
    arm = make_arm()
    kin = Ur5eKinematics()
    kin.set_tcp(np.array(FOLLOWER_DEFAULT.tcp_offset_flange))
    target = arm.tcp_pose_base.copy()
    target[:3] += [0.01, -0.01, 0.005]
    target[3:] = (Rotation.from_rotvec(target[3:]) * Rotation.from_rotvec([0.05, 0, 0])).as_rotvec()
    for _ in range(60):
        q_prev = arm.q.copy()
        arm.servo_l(target, 0.1, 300.0)
        arm.step_motion(DT)
        np.testing.assert_allclose(arm.qd, (arm.q - q_prev) / DT, atol=1e-9)
        M, J = kin.fk_jacobian(arm.q)
        np.testing.assert_allclose(arm.tcp_pose_base[:3], M.translation, atol=1e-12)
        np.testing.assert_allclose(
            Rotation.from_rotvec(arm.tcp_pose_base[3:]).as_matrix(), M.rotation, atol=1e-12
        )
        np.testing.assert_allclose(arm.tcp_speed_base, J @ arm.qd, atol=1e-12)
    assert np.linalg.norm(arm.tcp_speed_base[:3]) > 0.01  # it really moved


def test_out_of_reach_servo_target_is_a_protective_stop() -> None:
    arm = make_arm()
    far = arm.tcp_pose_base.copy()
    far[0] = 1.5  # beyond the UR5e's 0.85 m
    assert arm.servo_l(far, 0.1, 300.0)  # accepted; checked when tracked
    arm.step_motion(DT)
    assert arm.safety_status_bits & SafetyBit.PROTECTIVE_STOP
    assert "out of reach" in arm.fault_reason
    assert not arm.program_running
    assert not arm.servo_l(arm.tcp_pose_base.copy(), 0.1, 300.0)  # refused now
    q = arm.q.copy()
    run(arm, 0.1)
    np.testing.assert_allclose(arm.q, q, atol=1e-9)  # never clamped towards the target


def test_joint_limit_is_a_protective_stop() -> None:
    q6 = HOME_Q[5]
    q_max = (*UR_MODELS["ur5e"].q_max[:5], q6 + 0.05)
    arm = make_arm(q_max=q_max)
    target = arm.tcp_pose_base.copy()  # turn the tool about its own z: joint 6 only
    target[3:] = (Rotation.from_rotvec(target[3:]) * Rotation.from_rotvec([0, 0, 0.2])).as_rotvec()
    run(arm, 0.05, target)
    assert arm.safety_status_bits & SafetyBit.PROTECTIVE_STOP
    assert "joint limit" in arm.fault_reason
    assert arm.q[5] <= q6 + 0.05
    # moveL checks its target before moving
    arm2 = make_arm(q_max=q_max)
    assert arm2.move_l(target, 0.1, 0.5) is False
    assert "joint limit" in arm2.fault_reason and arm2.motion == Motion.IDLE


def test_out_of_reach_move_l_is_refused() -> None:
    arm = make_arm()
    far = arm.tcp_pose_base.copy()
    far[2] = 1.4
    assert arm.move_l(far, 0.1, 0.5) is False
    assert arm.safety_status_bits & SafetyBit.PROTECTIVE_STOP and "out of reach" in arm.fault_reason


def test_joint_speed_limit_is_a_protective_stop() -> None:
    arm = make_arm()
    jump = arm.tcp_pose_base.copy()
    jump[1] += 0.15  # a jump, with the shortest lag: joints would exceed pi rad/s
    run(arm, 0.1, jump, lookahead=0.03, gain=2000.0)
    assert arm.safety_status_bits & SafetyBit.PROTECTIVE_STOP
    assert "speed" in arm.fault_reason
    run(arm, 1.0)
    assert arm.motion == Motion.IDLE and np.allclose(arm.qd, 0.0)


def test_servo_stop_decelerates_at_the_given_rate() -> None:
    arm = make_arm()
    target = arm.tcp_pose_base.copy()
    for _ in range(round(1.0 / DT)):  # steady 20 mm/s
        target[0] += 0.02 * DT
        arm.servo_l(target, 0.1, 300.0)
        arm.step_motion(DT)
    x0 = arm.tcp_pose_base[0]
    assert arm.servo_stop(0.1)
    steps = 0
    while arm.motion != Motion.IDLE and steps < 1000:
        arm.step_motion(DT)
        steps += 1
    assert steps * DT == pytest.approx(0.2, abs=0.01)  # 20 mm/s at 0.1 m/s^2
    assert arm.tcp_pose_base[0] - x0 == pytest.approx(0.02**2 / (2 * 0.1), rel=0.1)  # 2 mm
    run(arm, 0.01)
    np.testing.assert_allclose(arm.tcp_speed_base, 0.0, atol=1e-12)
    assert arm.program_running  # servoStop does not end the program


def test_watchdog_stops_the_program() -> None:
    arm = make_arm()
    arm.set_watchdog(10.0)
    for _ in range(40):  # kicked every tick: fine
        arm.kick_watchdog()
        arm.step_motion(DT)
    assert arm.runtime_state == RuntimeState.PLAYING
    run(arm, 0.11)
    assert arm.runtime_state == RuntimeState.STOPPED and "watchdog" in arm.fault_reason
    assert not arm.servo_l(arm.tcp_pose_base.copy(), 0.1, 300.0)


def test_non_finite_servo_target_stops_the_program() -> None:
    arm = make_arm()
    bad = arm.tcp_pose_base.copy()
    bad[2] = math.nan
    assert arm.servo_l(bad, 0.1, 300.0) is False
    assert arm.runtime_state == RuntimeState.STOPPED
    assert arm.start_program()  # no safety stop: the program may be started again
