"""The sim arms' kinematic models: :mod:`ur_surface.kinematics` (UR's DH tables, pinocchio).

The controller side (preflight reach checks), the mock and the fake controller use the same
models: each simulated arm is the :class:`ur_surface.kinematics.URKinematics` of its
``model`` (``robot.model`` for the follower). :func:`home_joints` gives a model's start joints
when the config leaves ``q_init`` null. :class:`Ur5eKinematics` / :func:`build_ur5e_model` are
the UR5e's (the plate robot's, and the tests').
Per-call costs are a few microseconds; the per-tick users (:mod:`ur_surface_sim.plant`) call
:meth:`URKinematics.fk_jacobian` once per tick on preallocated arrays.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ur_surface.kinematics import (
    MODEL_NAMES,
    UR_MODELS,
    URKinematics,
    build_model,
    pose_to_se3,
    se3_to_pose,
)

__all__ = [
    "MODEL_NAMES",
    "UR5E_DH_A",
    "UR5E_DH_ALPHA",
    "UR5E_DH_D",
    "UR_MODELS",
    "URKinematics",
    "Ur5eKinematics",
    "build_model",
    "build_ur5e_model",
    "home_joints",
    "pose_to_se3",
    "se3_to_pose",
]

UR5E_DH_A = UR_MODELS["ur5e"].a
UR5E_DH_D = UR_MODELS["ur5e"].d
UR5E_DH_ALPHA = UR_MODELS["ur5e"].alpha


def build_ur5e_model(q_min: np.ndarray | None = None, q_max: np.ndarray | None = None) -> pin.Model:
    """The UR5e's pinocchio model with frames ``flange`` and ``tcp``."""
    return build_model("ur5e", q_min, q_max)


class Ur5eKinematics(URKinematics):
    """:class:`URKinematics` of the UR5e."""

    def __init__(self, q_min: np.ndarray | None = None, q_max: np.ndarray | None = None) -> None:
        super().__init__("ur5e", q_min, q_max)


def home_joints(model: str) -> tuple[float, ...]:
    """Start joints (6,) [rad] of arm ``model`` with its flange where the paper's UR5e has it at
    :data:`ur_surface_sim.params.HOME_Q` (pointing down above the plate), by IK from those
    joints (the same branch); the UR5e's are those joints exactly. ValueError ``robots: ...``
    when the model does not reach the pose.
    """
    from ur_surface_sim.params import HOME_MODEL, HOME_Q

    if model == HOME_MODEL:
        return HOME_Q
    seed = np.array(HOME_Q)
    target = URKinematics(HOME_MODEL).fk(seed)[0].copy()  # the flange (no TCP set)
    kin = URKinematics(model)
    q, dp, dr = kin.ik(target, seed)
    if dp > 1e-6 or dr > 1e-6:
        raise ValueError(f"robots: the {model.upper()} does not reach the home pose (flange at "
                         f"{np.round(target.translation, 3).tolist()} m, pointing down): set "
                         "its sim.robots q_init")
    return tuple(float(v) for v in q)
