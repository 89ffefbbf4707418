"""Reachability of a sequence of TCP poses by inverse kinematics, with margins.

A pose is *reachable* when damped-least-squares IK (:meth:`URKinematics.ik`) converges to it
(residual under :data:`REACH_TOLERANCE`) at joint angles that keep

- every joint at least ``joint_margin`` [rad] inside its limits,
- the elbow and the wrist at least ``singularity_margin`` [rad] away from their singularities
  (``|sin q3|``, ``|sin q5|`` as angles) and the wrist point at least ``shoulder_margin`` [m]
  away from the shoulder singularity (:meth:`URKinematics.singularity_distances`).

The first pose is solved from a few seed configurations (UR's usual "elbow up, wrist down"
families, turned towards the target) and the best solution is kept (largest distance from the
singularities, the elbow above the mounting plane); every next pose is solved from the previous
one, as the arm moves continuously and cannot jump branches on the way. With a tilt allowance,
each pose is also solved with the tool tilted by ``max_tilt`` [rad] in eight directions around
its z axis (the controller turns the tool towards the estimated surface normal by up to that
much, ``limits.max_tilt``).

Pure maths: poses (6,) [m, rad rotvec] in the robot's base frame at the TCP.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ur_surface.kinematics import URKinematics, pose_to_se3

#: [m] IK position residual above which a pose counts as out of reach (rotation: x 0.1 m)
REACH_TOLERANCE = 1e-4
#: number of tilt directions around the tool z tried with a tilt allowance
TILT_DIRECTIONS = 8
_JOINT_NAMES = ("base", "shoulder", "elbow", "wrist 1", "wrist 2", "wrist 3")


@dataclass(frozen=True)
class Margins:
    """How far inside its limits a reachable configuration must stay."""

    joint: float = math.radians(5.0)  #: [rad] from each joint limit
    singularity: float = math.radians(5.0)  #: [rad] elbow and wrist
    shoulder: float = 0.05  #: [m] wrist point from the shoulder singularity


@dataclass(frozen=True)
class ReachProblem:
    """Why pose ``index`` (of the sequence given) is not reachable.

    ``tilt`` [rad]: what it was tilted by (0: as given).
    """

    index: int
    tilt: float
    reason: str


def seeds(target_base: np.ndarray) -> list[np.ndarray]:
    """Starting configurations for the first IK.

    Base turned towards the target, shoulder and elbow in the two usual postures, the wrist
    down or up.
    """
    q1 = math.atan2(float(target_base[1]), float(target_base[0]))
    out = []
    for base in (q1, q1 + math.pi, q1 - math.pi / 2, q1 + math.pi / 2):
        for shoulder, elbow in ((-1.57, 1.57), (-1.0, 2.0), (-2.1, -1.57)):
            for wrist2 in (-1.57, 1.57):
                out.append(np.array([base, shoulder, elbow, -1.57 - 0.5 * elbow, wrist2, 0.0]))
    return out


def _nearest_turn(q: np.ndarray, ref: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The same configuration with each joint moved by whole turns as close to ``ref`` as allowed.

    IK's answer is only defined modulo 2 pi per joint; the arm gets there from ``ref``
    continuously. The joint limits bound the turns.
    """
    q = ref + np.remainder(q - ref + math.pi, 2.0 * math.pi) - math.pi
    for i in range(6):
        while q[i] > hi[i]:
            q[i] -= 2.0 * math.pi
        while q[i] < lo[i]:
            q[i] += 2.0 * math.pi
    return q


class ReachChecker:
    """IK-based reach checks on one arm model with one TCP (see the module docstring)."""

    def __init__(self, kin: URKinematics, margins: Margins | None = None) -> None:
        self.kin = kin
        self.margins = margins or Margins()

    def violation(self, q: np.ndarray) -> str:
        """"" when ``q`` keeps every margin, else what it violates (one phrase)."""
        m, kin = self.margins, self.kin
        lo, hi = kin.q_min, kin.q_max
        for i in range(6):
            room = min(q[i] - lo[i], hi[i] - q[i])
            if room < m.joint:
                return (f"joint {i + 1} ({_JOINT_NAMES[i]}) at {math.degrees(q[i]):.1f} deg, "
                        f"within {math.degrees(m.joint):.0f} deg of its limit")
        elbow, wrist, shoulder = kin.singularity_distances(q)
        if elbow < m.singularity:
            return (f"elbow singularity (arm stretched: elbow {math.degrees(elbow):.1f} deg from "
                    f"straight, margin {math.degrees(m.singularity):.0f} deg)")
        if wrist < m.singularity:
            return (f"wrist singularity (wrist 2 at {math.degrees(wrist):.1f} deg from aligning "
                    f"wrists 1 and 3, margin {math.degrees(m.singularity):.0f} deg)")
        if shoulder < m.shoulder:
            return (f"shoulder singularity (wrist {shoulder * 1e3:.0f} mm from the base axis "
                    f"cylinder, margin {m.shoulder * 1e3:.0f} mm)")
        return ""

    def solve(self, pose_base: np.ndarray, q0: np.ndarray, ref: np.ndarray | None = None
              ) -> tuple[np.ndarray | None, str]:
        """IK from ``q0``: (q, "") when reachable within the margins, else (q or None, why).

        The joints are taken in the turn nearest ``ref`` (default ``q0``).
        """
        M = pose_to_se3(pose_base)
        q, dp, dr = self.kin.ik(M, q0, iterations=60, tol=1e-6, damping=1e-5)
        if dp + 0.1 * dr > REACH_TOLERANCE:
            return None, self._out_of_reach(M, dp, dr)
        q = _nearest_turn(q, q0 if ref is None else ref, self.kin.q_min, self.kin.q_max)
        return q, self.violation(q)

    def _out_of_reach(self, M: pin.SE3, dp: float, dr: float) -> str:
        """Why IK failed, in the arm's terms.

        The wrist point's distance from the shoulder against the datasheet reach when that is
        the cause, else the IK residual.
        """
        spec = self.kin.spec
        flange = M * self.kin.model.frames[self.kin.tcp_id].placement.inverse() * \
            self.kin.model.frames[self.kin.flange_id].placement
        p05 = flange.translation - spec.d[5] * flange.rotation[:, 2]
        r = float(np.linalg.norm(p05 - np.array([0.0, 0.0, spec.d[0]])))
        arm_len = abs(spec.a[1]) + abs(spec.a[2])
        if r > arm_len * 0.999:
            return (f"out of reach: the wrist would be {r:.3f} m from the shoulder, the "
                    f"{spec.name.upper()}'s arm spans {arm_len:.3f} m (reach {spec.reach} m)")
        return f"out of reach (IK residual {dp * 1e3:.1f} mm, {math.degrees(dr):.1f} deg)"

    def first(self, pose_base: np.ndarray, q_seed: np.ndarray | None = None
              ) -> tuple[np.ndarray | None, str]:
        """The best reachable configuration for the first pose.

        From ``q_seed`` (e.g. the arm's actual joints) if given, else from :func:`seeds`.
        (None, why) when none is.
        """
        candidates = [q_seed] if q_seed is not None else seeds(np.asarray(pose_base[:3]))
        best, best_score, why = None, -1.0, "out of reach"
        for q0 in candidates:
            # from a seed: the turn nearest zero (an arm's joints usually are); from the arm's
            # own joints: the nearest to them
            ref = np.zeros(6) if q_seed is None else np.asarray(q0, dtype=float)
            q, problem = self.solve(pose_base, np.asarray(q0, dtype=float), ref)
            if q is None:
                why = problem if best is None else why
                continue
            if problem:
                why = problem
                continue
            elbow, wrist, shoulder = self.kin.singularity_distances(q)
            score = min(elbow, wrist, 10.0 * shoulder)
            if self.kin.data.oMi[3].translation[2] < 0.0:
                score -= 10.0  # elbow under the mounting plane: only if nothing else reaches
            if score > best_score:
                best, best_score = q, score
        return (best, "") if best is not None else (None, why)

    def sequence(self, poses_base: np.ndarray, max_tilt=0.0,
                 q_seed: np.ndarray | None = None) -> ReachProblem | None:
        """Check poses (N, 6) in order; the first problem, or None when all are reachable.

        Each pose as given and tilted by ``max_tilt`` [rad] (one value, or one per pose; 0: not
        tilted).
        """
        tilts = np.broadcast_to(np.asarray(max_tilt, dtype=float), (len(poses_base),))
        q, why = self.first(poses_base[0], q_seed)
        if q is None:
            return ReachProblem(0, 0.0, why)
        for i, pose in enumerate(poses_base):
            q_next, why = self.solve(pose, q)
            if q_next is None or why:
                return ReachProblem(i, 0.0, why)
            q = q_next
            if tilts[i] > 0.0:
                for tilted in tilted_poses(pose, float(tilts[i])):
                    q_t, why = self.solve(tilted, q)
                    if q_t is None or why:
                        return ReachProblem(i, float(tilts[i]), why)
        return None


def tilted_poses(pose_base: np.ndarray, tilt: float) -> list[np.ndarray]:
    """``pose_base`` with its tool z tilted by ``tilt`` [rad], one pose per tilt direction.

    The axes are :data:`TILT_DIRECTIONS` in the tool xy plane (rotations about the TCP).
    """
    R = pin.exp3(np.asarray(pose_base[3:], dtype=float))
    out = []
    for k in range(TILT_DIRECTIONS):
        a = 2.0 * math.pi * k / TILT_DIRECTIONS
        axis_tool = np.array([math.cos(a), math.sin(a), 0.0])
        Rt = R @ pin.exp3(tilt * axis_tool)
        p = np.empty(6)
        p[:3] = pose_base[:3]
        p[3:] = pin.log3(Rt)
        out.append(p)
    return out
