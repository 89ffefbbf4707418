"""The simulated arm is ``robot.model``: its DH table, joint and speed limits and reach are the
ones the pre-connect checks use (ur_surface.robot_models), on the mock and the fake alike."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ur_surface.config import ConfigError, load_config
from ur_surface.kinematics import URKinematics, pose_to_se3
from ur_surface.robot_models import MODEL_NAMES, ur_model
from ur_surface_sim.fake_controller.world_backend import WorldRobot
from ur_surface_sim.params import HOME_Q
from ur_surface_sim.world import World

PAPER = Path(__file__).resolve().parents[2] / "config" / "paper.yaml"
DT = 0.002


def world_of(model: str) -> World:
    return World(load_config(PAPER, [f"robot.model={model}"]).sim)


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_the_follower_is_the_configured_model_at_the_same_home_pose(model: str) -> None:
    world = world_of(model)
    arm = world.arm("follower")
    assert arm.model == model
    assert world.arm("plate").model == "ur5e"  # the paper's plate robot, whatever the follower
    kin = URKinematics(model)
    kin.set_tcp(np.array(world.config.robot("follower").tcp_offset_flange))
    rep = arm.reported
    # the reported joints and TCP pose are consistent through the model's own DH table
    np.testing.assert_allclose(kin.tcp_pose(np.array(rep.actual_q)), rep.actual_TCP_pose,
                               atol=1e-9)
    # every model starts with its flange where the paper's UR5e has it (tool down, above the
    # plate): the joints differ, the pose does not
    ref = URKinematics("ur5e").fk(np.array(HOME_Q))[0]
    flange = kin.fk(np.array(rep.actual_q))[0]
    assert np.linalg.norm(flange.translation - ref.translation) < 1e-6
    np.testing.assert_allclose(flange.rotation, ref.rotation, atol=1e-6)
    if model != "ur5e":
        assert np.abs(np.array(rep.actual_q) - HOME_Q).max() > 0.01
    np.testing.assert_array_equal(arm.kin.q_max, ur_model(model).q_max)


def test_a_pose_the_ur5e_reaches_is_out_of_reach_for_the_ur3e() -> None:
    target = np.array([0.7, 0.0, 0.25, np.pi, 0.0, 0.0])  # 0.7 m out: UR5e 0.85 m, UR3e 0.5 m
    arm5 = world_of("ur5e").arm("follower")
    assert arm5.move_l(target, 0.25, 1.2)
    arm3 = world_of("ur3e").arm("follower")
    assert not arm3.move_l(target, 0.25, 1.2)
    assert "out of reach" in arm3.fault_reason


@pytest.mark.parametrize(("model", "stops"), [("ur5e", False), ("ur10e", True)])
def test_joint_speed_limits_are_the_models(model: str, stops: bool) -> None:
    # a moveJ of the base joint at 2.5 rad/s: within the UR5e's 180 deg/s, over the UR10e's 120
    world = world_of(model)
    robot = WorldRobot(world, "follower")
    assert robot.program_started()
    arm = robot.arm
    q1 = arm.q + np.array([1.2, 0, 0, 0, 0, 0])
    robot.move_j(q1, 2.5, 20.0)
    for _ in range(int(1.5 / DT)):
        robot.cycle()
        world.advance(DT)
    assert bool(arm.fault_reason) is stops, arm.fault_reason
    if stops:
        assert "joint 1 speed" in arm.fault_reason
    else:
        np.testing.assert_allclose(arm.q, q1, atol=1e-3)


def test_the_ur10e_tracks_a_servo_target_through_its_own_kinematics() -> None:
    world = world_of("ur10e")
    arm = world.arm("follower")
    target = arm.tcp_pose_base.copy()
    target[:3] += (0.05, -0.03, 0.02)
    for _ in range(int(1.0 / DT)):
        assert arm.servo_l(target, 0.1, 300.0)
        world.advance(DT)
    np.testing.assert_allclose(arm.reported.actual_TCP_pose[:3], target[:3], atol=1e-4)
    kin = URKinematics("ur10e")
    kin.set_tcp(arm.kin.tcp_offset_flange)
    M = kin.fk(np.array(arm.reported.actual_q))[1]
    np.testing.assert_allclose(M.translation, target[:3], atol=1e-4)
    assert np.linalg.norm(pose_to_se3(target).translation - M.translation) < 1e-4


def test_a_sim_robot_that_names_another_model_than_robot_model() -> None:
    # the plate robot may be any model; q_init null puts it at the home pose of that model
    cfg = load_config(PAPER, ["robot.model=ur16e"])
    assert cfg.sim.robot("follower").model == "ur16e"
    assert cfg.sim.robot("plate").model == "ur5e"
    with pytest.raises(ConfigError) as err:
        load_config(PAPER, ["sim.plant.q_max=[6, 6, 0.5, 6, 6, 6]", "robot.model=ur10e"])
    assert "q_init[2] of 'follower'" in str(err.value)
