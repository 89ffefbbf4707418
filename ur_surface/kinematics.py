"""Kinematic models of the UR e-series and UR20/UR30 arms, built with pinocchio from UR's DH tables.

The figures (UR's DH tables, joint and speed limits, reach) are in
:mod:`ur_surface.robot_models`. The model is a chain of six revolute-z joints; joint i+1 sits at
``Tz(d_i) Tx(a_i) Rx(alpha_i)`` in joint i's frame and the flange at the same transform after
joint 6. Frames: ``"flange"`` (UR's tool flange, tool0) and ``"tcp"`` (flange * TCP offset, set
by :meth:`URKinematics.set_tcp`). Poses are in the robot's base frame (UR's base, z up), joint
angles in UR's zero convention.

These are the nominal parameters: every real arm carries its own factory calibration (a few
millimetres off the nominal chain, not published per arm), so a reach check on this model needs
a margin, and a pose computed from joint angles here is not the controller's ``actual_TCP_pose``
to the millimetre.

Pure maths: no driver, file or simulator knows of this module's callers.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ur_surface.robot_models import DEFAULT_MODEL, MODEL_NAMES, UR_MODELS, URModel, ur_model

__all__ = ["DEFAULT_MODEL", "MODEL_NAMES", "UR_MODELS", "URKinematics", "URModel", "build_model",
           "pose_to_se3", "se3_to_pose", "ur_model"]


def _dh_placement(a: float, d: float, alpha: float) -> pin.SE3:
    """Fixed part of one DH step, ``Tz(d) Tx(a) Rx(alpha)``."""
    c, s = math.cos(alpha), math.sin(alpha)
    R = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return pin.SE3(R, np.array([a, 0.0, d]))


def build_model(name: str = "ur5e", q_min=None, q_max=None) -> pin.Model:
    """A pinocchio :class:`pin.Model` of arm ``name`` with frames ``flange`` and ``tcp``.

    ``q_min``/``q_max`` (6,) [rad] override the model's joint limits.
    """
    m = ur_model(name)
    model = pin.Model()
    model.name = m.name
    parent = 0
    placement = pin.SE3.Identity()
    for i in range(6):
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        model.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
        placement = _dh_placement(m.a[i], m.d[i], m.alpha[i])
    flange = model.addFrame(pin.Frame("flange", parent, 0, placement, pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame("tcp", parent, flange, placement, pin.FrameType.OP_FRAME))
    model.lowerPositionLimit = np.asarray(m.q_min if q_min is None else q_min, dtype=float).copy()
    model.upperPositionLimit = np.asarray(m.q_max if q_max is None else q_max, dtype=float).copy()
    return model


def pose_to_se3(pose: np.ndarray) -> pin.SE3:
    """UR pose (6,) [m, rad rotvec] -> pin.SE3."""
    return pin.SE3(pin.exp3(np.asarray(pose[3:], dtype=float)), np.asarray(pose[:3], dtype=float))


def se3_to_pose(M: pin.SE3, out: np.ndarray | None = None) -> np.ndarray:
    """pin.SE3 -> UR pose (6,) [m, rad rotvec] (rotation angle in [0, pi])."""
    if out is None:
        out = np.empty(6)
    out[:3] = M.translation
    out[3:] = pin.log3(M.rotation)
    return out


class URKinematics:
    """Forward kinematics, TCP Jacobian and damped-least-squares IK of one UR arm.

    Base frame, on preallocated buffers. ``name``: one of :data:`MODEL_NAMES`.
    """

    def __init__(self, name: str = "ur5e", q_min=None, q_max=None) -> None:
        self.spec = ur_model(name)
        self.model = build_model(name, q_min, q_max)
        self.data = self.model.createData()
        self.flange_id = self.model.getFrameId("flange")
        self.tcp_id = self.model.getFrameId("tcp")
        self._flange_placement = self.model.frames[self.flange_id].placement.copy()
        self.tcp_offset_flange = np.zeros(6)  #: (6,) TCP in the flange frame [m, rad rotvec]
        self._J = np.zeros((6, 6))

    @property
    def q_min(self) -> np.ndarray:
        """Lower joint limits (6,) [rad]."""
        return self.model.lowerPositionLimit

    @property
    def q_max(self) -> np.ndarray:
        """Upper joint limits (6,) [rad]."""
        return self.model.upperPositionLimit

    def set_tcp(self, tcp_offset_flange: np.ndarray) -> None:
        """Set the TCP (6,) [m, rad rotvec] in the flange frame."""
        self.tcp_offset_flange[:] = tcp_offset_flange
        frame = self.model.frames[self.tcp_id]
        frame.placement = self._flange_placement * pose_to_se3(self.tcp_offset_flange)
        self.model.frames[self.tcp_id] = frame

    def fk(self, q: np.ndarray) -> tuple[pin.SE3, pin.SE3]:
        """(flange, tcp) placements in the base frame at joint positions ``q`` (6,) [rad]."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.flange_id], self.data.oMf[self.tcp_id]

    def tcp_pose(self, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """TCP pose (6,) [m, rad rotvec], base frame, at ``q``."""
        return se3_to_pose(self.fk(q)[1], out)

    def fk_jacobian(self, q: np.ndarray) -> tuple[pin.SE3, np.ndarray]:
        """TCP placement and its (6, 6) Jacobian at ``q``.

        The Jacobian maps qd [rad/s] to the TCP twist, linear [m/s] and angular [rad/s], base
        axes (pinocchio's LOCAL_WORLD_ALIGNED). Both are owned by this object and overwritten
        by the next call.
        """
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        self._J[:] = pin.getFrameJacobian(
            self.model, self.data, self.tcp_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return self.data.oMf[self.tcp_id], self._J

    def flange(self) -> pin.SE3:
        """Flange placement of the last :meth:`fk` / :meth:`fk_jacobian` call (base frame)."""
        return self.data.oMf[self.flange_id]

    def ik(self, target_tcp_base: pin.SE3, q0: np.ndarray, iterations: int = 200,
           tol: float = 1e-9, damping: float = 1e-6) -> tuple[np.ndarray, float, float]:
        """Damped-least-squares IK from ``q0`` (set-up and reach checks, not per tick).

        Returns ``(q, position residual [m], rotation residual [rad])``; the branch is the one
        reached from ``q0``.
        """
        q = np.array(q0, dtype=float)
        err = np.zeros(6)
        for _ in range(iterations):
            M, J = self.fk_jacobian(q)
            err[:3] = target_tcp_base.translation - M.translation
            err[3:] = pin.log3(target_tcp_base.rotation @ M.rotation.T)
            if float(err @ err) < tol * tol:
                break
            JJt = J @ J.T
            JJt[np.diag_indices(6)] += damping
            q += J.T @ np.linalg.solve(JJt, err)
        M = self.fk(q)[1]
        dp = float(np.linalg.norm(target_tcp_base.translation - M.translation))
        dr = float(np.linalg.norm(pin.log3(target_tcp_base.rotation @ M.rotation.T)))
        return q, dp, dr

    def singularity_distances(self, q: np.ndarray) -> tuple[float, float, float]:
        """How far ``q`` is from UR's three singularities: (elbow [rad], wrist [rad], shoulder [m]).

        Elbow: ``|sin q3|`` as an angle (0: arm stretched). Wrist: ``|sin q5|`` as an angle (0:
        wrist 1 and 3 axes aligned). Shoulder: ``r - d4`` with ``r`` the distance of the wrist
        point ``p05 = p_flange - d6 z_flange`` from the base z axis (UR's analytic IK has
        ``q1 = atan2(p05) +- acos(d4 / r)``: the two shoulder branches meet at ``r = d4``).
        """
        pin.framesForwardKinematics(self.model, self.data, q)
        flange = self.data.oMf[self.flange_id]
        p05 = flange.translation - self.spec.d[5] * flange.rotation[:, 2]
        elbow = math.asin(min(1.0, abs(math.sin(float(q[2])))))
        wrist_angle = math.asin(min(1.0, abs(math.sin(float(q[4])))))
        return elbow, wrist_angle, float(math.hypot(p05[0], p05[1]) - self.spec.d[3])
