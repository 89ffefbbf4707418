"""Pre-run checks that only the simulation can make: where the simulated surface is.

On the mock (and the fake, which runs the same world) the surface's shape and pose are known
before the run, so three more things are knowable before anything moves:

- the tool tip at ``task.start_pose_base`` is not inside the surface (the arm would be pushed
  into it, a protective stop on the contact force);
- the moveL from the arm's initial pose to the start pose does not pass through it;
- the approach along the tool z meets it within ``task.approach_max_distance``.

:func:`sim_findings` returns :class:`ur_surface.preflight.findings.Finding` records like the
controller-side checks (:mod:`ur_surface.preflight.static`); :func:`probe_mock` reads the
mock's arm as ``ur-surface check --mock`` sees it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ur_surface.drivers.base import RuntimeState
from ur_surface.preflight.findings import FAIL, PASS, Finding
from ur_surface.preflight.robot_checks import RobotSnapshot
from ur_surface.robot_models import dashboard_name
from ur_surface_sim.kinematics import pose_to_se3
from ur_surface_sim.world import World

#: [m] step of the marches along the moveL and the approach
STEP = 0.001


def _depth(world: World, arm, tip_base: np.ndarray) -> float:
    """Largest penetration [m] of ``tip_base`` (3,) into any surface the arm can touch (< 0:
    outside; -inf: beyond every surface's extent)."""
    deepest = -np.inf
    for pair in world._pairs:  # read only: the world's (arm, surface) contact bookkeeping
        if pair.arm is not arm:
            continue
        M_sb = pair.M_sb
        if pair.carrier is not None:
            M_sb = pair.K * pair.carrier.flange_base * pair.M_local
        x, y, z = M_sb.actInv(tip_base).tolist()
        deepest = max(deepest, pair.query(x, y, z)[0])
    return deepest


def sim_findings(config, robot: str = "follower") -> list[Finding]:
    """The three checks above, on a world built from ``config.sim`` (nothing is stepped)."""
    world = World(config.sim)
    arm = world.arm(robot)
    kind = config.sim.surface.kind
    tcp = pose_to_se3(np.asarray(config.robot.tcp_offset_flange, dtype=float))
    tip_tcp = tcp.actInv(np.asarray(arm.tool_tip_flange, dtype=float))  # tip in the TCP frame
    start = pose_to_se3(np.asarray(config.task.start_pose_base, dtype=float))
    tip = start.act(tip_tcp)
    d = _depth(world, arm, tip)
    if d > 0.0:
        return [Finding("sim surface", FAIL, (
            f"the tool tip would be {d * 1e3:.0f} mm inside the simulated {kind} "
            "(sim.surface): start above it"), "task.start_pose_base")]
    # the moveL: TCP along a line, orientation along the geodesic
    M0 = pose_to_se3(np.asarray(arm.tcp_pose_base, dtype=float))
    dp = start.translation - M0.translation
    w = pin.log3(M0.rotation.T @ start.rotation)
    n = max(2, int(np.linalg.norm(dp) / STEP))
    for s in np.linspace(0.0, 1.0, n):
        M = pin.SE3(M0.rotation @ pin.exp3(s * w), M0.translation + s * dp)
        if _depth(world, arm, M.act(tip_tcp)) > 0.0:
            return [Finding("sim surface", FAIL, (
                f"the moveL to the start pose passes through the simulated {kind} "
                "(sim.surface): choose a start pose the arm reaches from above the surface"),
                "task.start_pose_base")]
    z = start.rotation[:, 2]
    reach = config.task.approach_max_distance
    for s in np.arange(0.0, reach + STEP, STEP):
        if _depth(world, arm, tip + s * z) > 0.0:
            return [Finding("sim surface", PASS,
                            f"the approach touches the simulated {kind} after {s * 1e3:.0f} mm")]
    return [Finding("sim surface", FAIL, (
        f"the approach along the tool z does not touch the simulated {kind} within "
        f"task.approach_max_distance ({reach:g} m)"), "task.start_pose_base")]


def probe_mock(config, window: float = 2.0) -> RobotSnapshot:
    """Snapshot of the mock's follower arm over ``window`` seconds of world time.

    The payload is the arm's installation payload (:mod:`ur_surface_sim.plant.payload`, the
    simulated tool); no controller version (``"mock"``).
    """
    world = World(config.sim)
    arm = world.arm("follower")
    rep = arm.reported
    s = RobotSnapshot(
        robot_mode=int(rep.robot_mode), safety_mode=int(rep.safety_mode),
        # no other program can be running on the mock
        runtime_state=int(RuntimeState.STOPPED), version="mock", model=dashboard_name(arm.model),
        q=np.array(rep.actual_q), tcp_pose_base=np.array(rep.actual_TCP_pose),
        payload_mass=arm.payload.mass, payload_cog_flange=arm.payload.cog_flange.copy(),
    )
    period = 1.0 / float(config.robot.frequency)
    n = round(window / period)
    s.times, s.forces = np.zeros(n), np.zeros((n, 6))
    for k in range(n):
        world.advance(period)
        s.times[k] = world.t
        s.forces[k] = rep.actual_TCP_force
    s.speed_scaling = s.target_speed_fraction = rep.scalar("speed_scaling")
    return s
