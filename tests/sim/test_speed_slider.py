"""The speed slider slows the program's motions (servoL, moveL) as UR's time scaling does, and
an injected push of a hand on the tool is in the F/T reading; both ride on the fault schedule."""

from __future__ import annotations

import numpy as np
import pytest

from ur_surface_sim.params import FaultParams, SimConfig
from ur_surface_sim.plant import Motion
from ur_surface_sim.world import World

DT = 0.002


def move_time(fraction: float) -> tuple[float, float]:
    """(duration [s], speed_scaling read) of a 0.1 m moveL at 0.1 m/s with the slider set."""
    world = World(SimConfig(faults=(FaultParams(kind="speed_slider", t=0.0,
                                                magnitude=fraction),)))
    world.advance(DT)  # the setting applies at the first step
    arm = world.arm("follower")
    target = arm.tcp_pose_base.copy()
    target[0] += 0.1
    assert arm.move_l(target, 0.1, 1.0)
    t0 = world.t
    while arm.motion == Motion.MOVE and world.t < t0 + 10.0:
        world.advance(DT)
    np.testing.assert_allclose(arm.tcp_pose_base[:3], target[:3], atol=1e-6)
    return world.t - t0, arm.reported.scalar("speed_scaling")


def test_move_l_runs_slower_with_the_slider() -> None:
    full, s_full = move_time(1.0)
    half, s_half = move_time(0.5)
    assert s_full == 1.0 and s_half == 0.5
    assert half == pytest.approx(2.0 * full, rel=0.02)  # 1.1 s at 100 %, 2.2 s at 50 %


def servo_lag(fraction: float) -> float:
    """Distance [m] the TCP trails a servoL target moving at 0.05 m/s, after 1 s."""
    world = World(SimConfig())
    arm = world.arm("follower")
    arm.set_speed_slider(fraction)
    p0 = arm.tcp_pose_base.copy()
    target = p0.copy()
    for k in range(int(1.0 / DT)):
        target[0] = p0[0] + 0.05 * (k + 1) * DT
        assert arm.servo_l(target, 0.1, 300.0)
        world.advance(DT)
    return float(target[0] - arm.tcp_pose_base[0])


def test_servo_l_lags_more_with_the_slider() -> None:
    full, half = servo_lag(1.0), servo_lag(0.5)
    # T = lookahead + 2/gain = 0.107 s: a 5.3 mm lag at 100 %, twice that at 50 %
    assert full == pytest.approx(0.05 * (0.1 + 2.0 / 300.0), rel=0.05)
    assert half == pytest.approx(2.0 * full, rel=0.05)
    assert servo_lag(0.0) == pytest.approx(0.05, rel=0.01)  # at 0 % the arm holds still


def test_a_push_on_the_tool_is_read_by_the_sensor() -> None:
    push = FaultParams(kind="push", t=0.1, duration=0.2, magnitude=-20.0, axis=2)
    world = World(SimConfig(faults=(push,)))
    arm = world.arm("follower")
    z_tool = arm.R_tcp_base[:, 2].copy()  # pointing down at the start
    before = arm.reported.actual_TCP_force[:3].copy()
    world.advance_to(0.2, DT)
    during = arm.reported.actual_TCP_force[:3] - before
    # 20 N towards the flange: along -z of the tool, i.e. up (the sensor's noise is 0.3 N)
    np.testing.assert_allclose(during, -20.0 * z_tool, atol=2.0)
    assert arm.motion == Motion.IDLE and np.allclose(arm.tcp_speed_base, 0.0)  # it holds
    world.advance_to(0.4, DT)
    after = arm.reported.actual_TCP_force[:3] - before
    assert np.linalg.norm(after) < 2.0


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ValueError, match="speed_slider magnitude"):
        World(SimConfig(faults=(FaultParams(kind="speed_slider", magnitude=1.5),)))
    with pytest.raises(ValueError, match="push axis"):
        World(SimConfig(faults=(FaultParams(kind="push", magnitude=10.0, axis=4),)))
