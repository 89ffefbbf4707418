"""One ``ur-surface check`` session.

The static checks, a read-only look at the robot, the robot-side checks, reach from the arm's
actual joints, and the optional press test.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from scipy.spatial.transform import Rotation

from ur_surface.preflight.findings import FAIL, PASS, WARN, Finding, table
from ur_surface.preflight.robot_checks import RobotSnapshot, robot_findings
from ur_surface.preflight.static import (
    check_path_dynamics,
    check_reach,
    check_tool_direction,
    check_workspace,
    planned_poses,
    reach_checker,
)

__all__ = ["press_finding", "run_check", "table"]

PRESS_MIN = 5.0  #: [N] smallest push the press test counts
PRESS_ALIGNED = 0.8  #: share of the push that must lie along the tool z


def _static(config, q_seed) -> list[Finding]:
    try:
        planned = planned_poses(config)
    except ValueError as exc:
        return [Finding("path", FAIL, str(exc), "task.path")]
    findings = [check_tool_direction(config), check_workspace(config, planned),
                check_path_dynamics(config)]
    findings.append(check_reach(config, planned, q_seed))
    return findings


def run_check(config, snapshot: RobotSnapshot, *, extra: list[Finding] = (),
              press_test: bool = False) -> list[Finding]:
    """All findings of one check on a robot read as ``snapshot``.

    ``extra``: the caller's own findings, e.g. the simulated surface's on the mock.
    ``press_test``: interactive, on a robot.
    """
    kin = reach_checker(config).kin
    findings = _static(config, snapshot.q)
    findings += robot_findings(snapshot, config, kin)
    findings += list(extra)
    if press_test:
        if snapshot.version == "mock":
            findings.append(Finding("press test", WARN, "not possible on the mock"))
        else:
            # judged in the tool frame run will use: the config's TCP on the arm's joints
            findings.append(press_test_on_robot(config, kin.tcp_pose(snapshot.q)))
    return findings


def press_finding(rest: np.ndarray, pushed: np.ndarray, tcp_pose_base: np.ndarray,
                  force_sign: int) -> Finding:
    """Judge a push on the tool tip towards the flange (along -z of the tool).

    ``rest`` / ``pushed``: force readings (N, 6) [N], base axes, before and during the push;
    ``tcp_pose_base`` (6,): the tool frame the push is judged in (the config's TCP, where
    ``run`` reads the force). With ``robot.force_sign`` +1 the reading is the force on the
    tool (UR's convention): the push shows as a force along the tool's -z.
    """
    base = rest[:, :3].mean(axis=0)
    delta = pushed[:, :3] - base
    k = int(np.argmax(np.linalg.norm(delta, axis=1)))
    push_base = force_sign * delta[k]
    size = float(np.linalg.norm(push_base))
    if size < PRESS_MIN:
        return Finding("press test", FAIL, f"no push seen (largest change {size:.1f} N, needs "
                       f"{PRESS_MIN:g} N): push harder, or the sensor does not see the tool")
    R = Rotation.from_rotvec(tcp_pose_base[3:]).as_matrix()
    push_tool = R.T @ push_base
    along = float(-push_tool[2]) / size  # +1: exactly along the tool's -z, as expected
    text = (f"push of {size:.0f} N read as [{push_tool[0]:.1f}, {push_tool[1]:.1f}, "
            f"{push_tool[2]:.1f}] N in the tool frame")
    if along < -PRESS_ALIGNED:
        return Finding("press test", FAIL, f"{text}: the sign is reversed: set "
                       f"robot.force_sign: {-force_sign}", "robot.force_sign")
    if along < PRESS_ALIGNED:
        axis = "xyz"[int(np.argmax(np.abs(push_tool)))]
        return Finding("press test", FAIL, f"{text}: mostly along the tool {axis}, not z: the "
                       "TCP rotation or the sensor mounting is off", "robot.tcp_offset_flange")
    return Finding("press test", PASS, f"{text}: sign and frame as configured")


def press_test_on_robot(config, tcp_pose_base: np.ndarray, seconds: float = 4.0) -> Finding:
    """Ask the user to push the tool, read the force (read-only), judge it.

    The push is judged in the tool frame ``tcp_pose_base`` (6,) [m, rad], base frame.
    """
    from ur_surface.preflight import probe

    print("ur-surface check: press test: hands off the tool ...", file=sys.stderr, flush=True)
    rest = probe.probe_robot(config.robot.ip, float(config.robot.frequency), 1.0)
    print("ur-surface check: press test: now push the tool tip towards the flange (along the "
          f"tool's z axis) with 10-30 N for {seconds:g} s", file=sys.stderr, flush=True)
    time.sleep(0.5)
    pushed = probe.probe_robot(config.robot.ip, float(config.robot.frequency), seconds)
    return press_finding(rest.forces, pushed.forces, tcp_pose_base, int(config.robot.force_sign))
