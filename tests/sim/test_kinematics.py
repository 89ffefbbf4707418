"""ur_surface_sim.kinematics: the pinocchio UR5e against UR's published DH parameters; Jacobian; IK.

Also the default simulated cell (ur_surface_sim.params): both arms reach the paper's 50 mm circle
on the
plate with the plate tilted by +-pi/12 (the plate robot's sinusoid), within the joint limits.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from ur_surface.robot_models import UR_MODELS
from ur_surface_sim.kinematics import Ur5eKinematics, pose_to_se3, se3_to_pose
from ur_surface_sim.params import FOLLOWER_DEFAULT, HOME_Q, PLATE_ROBOT_DEFAULT

UR5E_Q_MIN, UR5E_Q_MAX = UR_MODELS["ur5e"].q_min, UR_MODELS["ur5e"].q_max

# Universal Robots, "DH parameters for calculations of kinematics and dynamics" (UR5e row),
# typed here again so that a typo in the module shows
A = [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0]
D = [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996]
ALPHA = [math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0]

rng = np.random.default_rng(11)


def dh_flange(q: np.ndarray) -> np.ndarray:
    """Standard DH: T = prod Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i); (4, 4) flange in base."""
    T = np.eye(4)
    for th, d, a, al in zip(q, D, A, ALPHA, strict=True):
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
        T = T @ np.array([[ct, -st * ca, st * sa, a * ct],
                          [st, ct * ca, -ct * sa, a * st],
                          [0.0, sa, ca, d],
                          [0.0, 0.0, 0.0, 1.0]])
    return T


@pytest.fixture(scope="module")
def kin() -> Ur5eKinematics:
    return Ur5eKinematics(np.array(UR5E_Q_MIN), np.array(UR5E_Q_MAX))


def test_zero_configuration_matches_the_published_geometry(kin: Ur5eKinematics) -> None:
    flange, _ = kin.fk(np.zeros(6))
    # stretched along base -x: x = a2 + a3, y = -(d4 + d6), z = d1 - d5
    np.testing.assert_allclose(flange.translation, [-0.8172, -0.2329, 0.0628], atol=1e-12)


def test_fk_matches_ur_dh_everywhere(kin: Ur5eKinematics) -> None:
    kin.set_tcp(np.zeros(6))
    for _ in range(50):
        q = rng.uniform(-2 * math.pi, 2 * math.pi, 6)
        flange, tcp = kin.fk(q)
        T = dh_flange(q)
        np.testing.assert_allclose(flange.translation, T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(flange.rotation, T[:3, :3], atol=1e-12)
        np.testing.assert_allclose(tcp.homogeneous, T, atol=1e-12)


def test_tcp_offset_is_in_the_flange_frame(kin: Ur5eKinematics) -> None:
    offset = np.array([0.01, -0.02, 0.1, 0.1, -0.2, 0.3])
    kin.set_tcp(offset)
    q = rng.uniform(-3, 3, 6)
    T_off = np.eye(4)
    T_off[:3, :3] = Rotation.from_rotvec(offset[3:]).as_matrix()
    T_off[:3, 3] = offset[:3]
    _, tcp = kin.fk(q)
    np.testing.assert_allclose(tcp.homogeneous, dh_flange(q) @ T_off, atol=1e-12)
    pose = kin.tcp_pose(q)
    np.testing.assert_allclose(pose_to_se3(pose).homogeneous, tcp.homogeneous, atol=1e-12)
    np.testing.assert_allclose(kin.tcp_offset_flange, offset)
    kin.set_tcp(np.zeros(6))


def test_pose_conversion_round_trip() -> None:
    for _ in range(20):
        rv = Rotation.random(random_state=rng.integers(1 << 30)).as_rotvec()
        pose = np.concatenate([rng.normal(size=3), rv])
        out = np.zeros(6)
        assert se3_to_pose(pose_to_se3(pose), out) is out
        np.testing.assert_allclose(out, pose, atol=1e-10)
        assert np.linalg.norm(out[3:]) <= math.pi


def test_jacobian_maps_qd_to_the_tcp_twist_in_base_axes(kin: Ur5eKinematics) -> None:
    kin.set_tcp(np.array([0.0, 0.0, 0.1, 0.0, 0.0, 0.0]))
    h = 1e-6
    for _ in range(10):
        q = rng.uniform(-3, 3, 6)
        qd = rng.normal(size=6)
        M, J = kin.fk_jacobian(q)
        twist = J @ qd
        p0, R0 = M.translation.copy(), M.rotation.copy()
        _, M1 = kin.fk(q + h * qd)
        np.testing.assert_allclose((M1.translation - p0) / h, twist[:3], atol=1e-5)
        omega = pin.log3(M1.rotation @ R0.T) / h  # angular velocity in base axes
        np.testing.assert_allclose(omega, twist[3:], atol=1e-5)
    kin.set_tcp(np.zeros(6))


def test_ik_is_consistent_with_fk(kin: Ur5eKinematics) -> None:
    q_ref = np.array(HOME_Q)
    for _ in range(10):
        q_true = q_ref + rng.uniform(-0.3, 0.3, 6)
        target = kin.fk(q_true)[1].copy()
        q, dp, dr = kin.ik(target, q_true + rng.uniform(-0.05, 0.05, 6))
        assert dp < 1e-9 and dr < 1e-9
        np.testing.assert_allclose(kin.fk(q)[1].homogeneous, target.homogeneous, atol=1e-9)


def test_ik_reports_an_out_of_reach_target(kin: Ur5eKinematics) -> None:
    q0 = np.array(HOME_Q)
    far = pin.SE3(np.eye(3), np.array([1.5, 0.0, 0.3]))  # the UR5e reaches 0.85 m
    _, dp, _ = kin.ik(far, q0)
    assert dp > 0.4


def test_model_joint_limits(kin: Ur5eKinematics) -> None:
    np.testing.assert_array_equal(kin.model.lowerPositionLimit, UR5E_Q_MIN)
    np.testing.assert_array_equal(kin.model.upperPositionLimit, UR5E_Q_MAX)
    assert UR5E_Q_MAX[2] == pytest.approx(math.pi)  # the elbow: +-180 deg on a UR5e


# --- the default cell (ur_surface_sim.params) ------------------------------------------------


def _within_limits(q: np.ndarray) -> bool:
    return bool(np.all(q >= np.array(UR5E_Q_MIN)) and np.all(q <= np.array(UR5E_Q_MAX)))


def test_default_follower_starts_above_the_plate_centre_tool_down() -> None:
    kin = Ur5eKinematics()
    kin.set_tcp(np.array(FOLLOWER_DEFAULT.tcp_offset_flange))
    _, tcp = kin.fk(np.array(HOME_Q))
    np.testing.assert_allclose(tcp.translation, [0.45, 0.0, 0.25], atol=1e-4)
    np.testing.assert_allclose(tcp.rotation[:, 2], [0.0, 0.0, -1.0], atol=1e-4)


def test_default_cell_reaches_the_circle_on_the_tilted_plate() -> None:
    kin = Ur5eKinematics()
    kin.set_tcp(np.array(FOLLOWER_DEFAULT.tcp_offset_flange))
    q = np.array(HOME_Q)
    down = Rotation.from_rotvec([math.pi, 0.0, 0.0])
    for tilt_axis in ("y", "x"):
        for tilt in (-math.pi / 12, 0.0, math.pi / 12):
            tilt_R = Rotation.from_euler(tilt_axis, tilt)
            for phi in np.linspace(0.0, 2 * math.pi, 9):
                on_plate = tilt_R.apply([0.05 * math.cos(phi), 0.05 * math.sin(phi), 0.0])
                target = pin.SE3((tilt_R * down).as_matrix(), np.array([0.45, 0, 0.2]) + on_plate)
                q, dp, dr = kin.ik(target, q)
                assert dp < 1e-6 and dr < 1e-6, (tilt_axis, tilt, phi)
                assert _within_limits(q)
    # the plate robot tilts its TCP (the plate centre) about its tool y by +-pi/12
    kin_p = Ur5eKinematics()
    kin_p.set_tcp(np.array(PLATE_ROBOT_DEFAULT.tcp_offset_flange))
    q0 = np.array(PLATE_ROBOT_DEFAULT.q_init)
    M0 = kin_p.fk(q0)[1].copy()
    for axis in ([0, 1, 0], [1, 0, 0]):
        for tilt in (-math.pi / 12, math.pi / 12):
            target = M0 * pin.SE3(pin.exp3(tilt * np.array(axis, dtype=float)), np.zeros(3))
            qp, dp, dr = kin_p.ik(target, q0)
            assert dp < 1e-6 and dr < 1e-6 and _within_limits(qp)
