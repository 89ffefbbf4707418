"""The fake controller's moveJ, speedL, forceMode and payload on the sim world (no sockets).

Each command goes through :class:`ur_surface_sim.fake_controller.world_backend.WorldRobot`, the
door the emulated control script uses, and the world is stepped as the fake's cycle does
(backend cycle, then world step).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ur_surface_sim.fake_controller.backend import ArmSample
from ur_surface_sim.fake_controller.world_backend import WorldRobot
from ur_surface_sim.params import FOLLOWER_DEFAULT, SimConfig, SurfaceParams
from ur_surface_sim.plant import Motion
from ur_surface_sim.plant.payload import G
from ur_surface_sim.world import World

DT = 0.002


def make(surface: bool = False) -> tuple[World, WorldRobot]:
    # a horizontal plane at z = 0.15 m under the follower's start (far away without contact)
    z = 0.15 if surface else -5.0
    plane = SurfaceParams(kind="plane", pose=(0.45, 0.0, z, 0, 0, 0), carried_by=None)
    world = World(SimConfig(robots=(FOLLOWER_DEFAULT,), surface=plane))
    robot = WorldRobot(world, "follower")
    assert robot.program_started()
    return world, robot


def run(world: World, robot: WorldRobot, seconds: float, until=None) -> int:
    n = 0
    for _ in range(int(seconds / DT)):
        n += 1
        robot.cycle()
        world.advance(DT)
        if until is not None and until():
            break
    return n


def test_movej_interpolates_in_joint_space_and_ends_at_the_target() -> None:
    world, robot = make()
    arm = robot.arm
    q0 = arm.q.copy()
    q1 = q0 + np.array([0.3, -0.2, 0.25, 0.1, -0.15, 0.4])
    robot.move_j(q1, 1.0, 2.0)
    assert not robot.motion_done()
    mid = []
    run(world, robot, 1.5, until=lambda: (mid.append(arm.q.copy()), robot.motion_done())[1])
    run(world, robot, 0.3)  # the servo settles on the last target
    np.testing.assert_allclose(arm.q, q1, atol=2e-4)
    # every intermediate configuration lies on the joint-space line q0 -> q1
    d = (q1 - q0) / np.linalg.norm(q1 - q0)
    for q in mid[10::40]:
        off = (q - q0) - ((q - q0) @ d) * d
        assert np.linalg.norm(off) < 5e-3
    # the leading joint (0.4 rad) at 1 rad/s, 2 rad/s^2: about 0.9 s, not instantaneous
    assert 0.6 < len(mid) * DT < 1.6


def test_movej_beyond_a_joint_limit_is_a_protective_stop() -> None:
    world, robot = make()
    q = robot.arm.q.copy()
    q[0] = 10.0
    robot.move_j(q, 1.0, 1.0)
    world.advance(DT)
    sample = ArmSample()
    robot.read(sample)
    assert sample.safety_status_bits & (1 << 2)
    assert not robot.motions.active


def test_speedl_moves_the_tcp_at_the_commanded_speed_until_stopped() -> None:
    world, robot = make()
    arm = robot.arm
    p0 = arm.tcp_pose_base[:3].copy()
    robot.speed_l(np.array([0.0, 0.02, 0.0, 0.0, 0.0, 0.0]), 0.5)
    run(world, robot, 1.0)
    v = arm.tcp_speed_base[:3]
    assert v[1] == pytest.approx(0.02, abs=1e-3) and abs(v[0]) < 1e-3
    assert arm.tcp_pose_base[1] - p0[1] == pytest.approx(0.02 * 0.96, abs=2.5e-3)  # ramp 40 ms
    robot.stop(1.0)
    run(world, robot, 0.5, until=robot.motion_done)
    assert robot.motion_done()
    assert np.linalg.norm(arm.tcp_speed_base) < 1e-6


def test_force_mode_presses_along_the_selected_axis_only() -> None:
    world, robot = make(surface=True)
    arm = robot.arm
    pose = arm.tcp_pose_base.copy()
    tip_to_plane = arm.tip_pos_base[2] - 0.15
    assert 0.0 < tip_to_plane < 0.2
    xy0 = arm.tcp_pose_base[:2].copy()
    # press down (the tool applies -10 N along base z), compliant in z only, 0.05 m/s limit
    robot.force_mode(np.zeros(6), np.array([0, 0, 1, 0, 0, 0]),
                     np.array([0, 0, -10.0, 0, 0, 0]), 2, np.array([0.1, 0.1, 0.05, 1, 1, 1]))
    run(world, robot, tip_to_plane / (0.002 * 10.0) + 2.0)  # 20 mm/s in free space
    assert arm.in_contact
    assert -arm.wrench_true_base[2] == pytest.approx(-10.0, abs=0.5)  # the tool pushes down
    np.testing.assert_allclose(arm.tcp_pose_base[:2], xy0, atol=1e-4)  # x, y held
    np.testing.assert_allclose(arm.tcp_pose_base[3:], pose[3:], atol=1e-4)
    robot.force_mode_stop()
    assert not robot.motions.active


def reading(world: World, robot: WorldRobot) -> ArmSample:
    sample = ArmSample()
    world.advance(DT)
    robot.read(sample)
    return sample


def test_payload_mismatch_leaks_gravity_that_changes_as_the_tool_tilts() -> None:
    world, robot = make()
    robot.payload.set_real(2.0, (0.0, 0.0, 0.05))
    robot.set_payload(2.0, np.array([0.0, 0.0, 0.05]))  # compensated exactly
    exact = reading(world, robot)
    robot.set_payload(1.5, np.array([0.0, 0.0, 0.05]))  # 0.5 kg short
    short = reading(world, robot)
    # the missing 0.5 kg weighs on the compensated reading (sensor noise ~0.1 N apart)
    assert short.tcp_force_base[2] - exact.tcp_force_base[2] == pytest.approx(-0.5 * G, abs=0.5)
    # the raw reading carries all 2 kg whatever is compensated
    assert short.ft_raw_wrench[2] == pytest.approx(exact.ft_raw_wrench[2], abs=0.5)
    assert exact.ft_raw_wrench[2] - exact.tcp_force_base[2] == pytest.approx(-2.0 * G, abs=4.0)
    robot.zero_ft_sensor()
    assert abs(reading(world, robot).tcp_force_base[2]) < 0.5  # zeroed here
    # tilt the tool 30 deg: the CoG's lever changes, a torque appears
    pose = robot.arm.tcp_pose_base.copy()
    pose[3:] = (Rotation.from_rotvec([0, np.radians(30), 0])
                * Rotation.from_rotvec(pose[3:])).as_rotvec()
    robot.move_l(pose, 0.2, 1.0)
    run(world, robot, 3.0, until=lambda: robot.arm.motion == Motion.IDLE)
    tilted = reading(world, robot)
    # 0.5 kg * 9.8 m/s^2 * 0.05 m (CoG 5 cm behind the TCP) * sin 30 deg = 0.12 N m
    assert np.linalg.norm(tilted.tcp_force_base[3:]) == pytest.approx(0.12, abs=0.04)
