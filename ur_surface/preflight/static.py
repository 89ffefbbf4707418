"""Everything that can be known from the config and the path file, checked before connecting.

:func:`precheck` returns one :class:`~ur_surface.preflight.findings.Finding` per item; ``run``
refuses to connect on the first fail (exit 2, its one line), ``check`` prints them all.

The poses the arm will be asked to reach, in order (:func:`planned_poses`):

1. ``task.start_pose_base`` (the moveL target);
2. the deepest point of the approach: the start moved ``task.approach_max_distance`` along its
   tool z (the approach faults there if it has not touched anything);
3. the path, anchored at the start pose (a CSV path row by row, the circle over one revolution
   or ``task.follow_duration``, whichever is shorter), and once more anchored at the deepest
   approach point (the contact lies somewhere between, box check only);
4. the end of the retract: the path's last pose moved ``task.retract_distance`` back along the
   tool z (the outward normal the retract follows is close to it).

Checks: every one of them inside ``limits.workspace_min/max``; the path's speed, angular speed
and acceleration within ``limits.max_tcp_speed``, ``limits.max_tcp_angular_speed`` and
``limits.max_path_acceleration``; the tool pointing into the surface (its z axis not above the
horizontal: the approach runs along it); every pose reachable by inverse kinematics on the
configured arm model (``robot.model``) with the joint-limit and singularity margins, the path and
the retract also with the tool tilted by ``limits.max_tilt`` (the controller turns the tool
towards the estimated normal by up to that much).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ur_surface.config import Config
from ur_surface.kinematics import URKinematics
from ur_surface.paths import CirclePath, read_pose_csv
from ur_surface.preflight.findings import FAIL, PASS, WARN, Finding
from ur_surface.preflight.reach import Margins, ReachChecker

#: reach-check sampling of the path: a pose every this much travel [m] (or 0.1 rad), at most
#: REACH_SAMPLES poses
REACH_STEP = 0.01
REACH_SAMPLES = 150
#: [rad] the tool z may point at most this far above the horizontal
MAX_TOOL_ELEVATION = 0.0


@dataclass(frozen=True)
class Planned:
    """One pose the run will command.

    ``key`` names where it comes from; ``tilt``: it is checked with the tilt allowance too.
    """

    key: str
    pose: np.ndarray
    tilt: bool = False


def _anchor(rows: np.ndarray, start: np.ndarray, frame: str) -> np.ndarray:
    """CSV rows (N, 7) -> base poses (N, 6), anchored at ``start`` for ``frame: start_tool``."""
    poses = np.empty((rows.shape[0], 6))
    if frame == "start_tool":
        R0 = Rotation.from_rotvec(start[3:6])
        poses[:, :3] = start[:3] + R0.apply(rows[:, 1:4])
        poses[:, 3:] = (R0 * Rotation.from_rotvec(rows[:, 4:7])).as_rotvec()
    else:
        poses[:, :] = rows[:, 1:7]
    return poses


def path_rows(config: Config, start: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """The path as (times (N,), base poses (N, 6), labels) anchored at ``start``."""
    path = config.task.path
    if path.kind == "csv":
        rows = read_pose_csv(path.csv.file)
        t = rows[:, 0] - rows[0, 0]
        labels = [f"task.path.csv row {i + 1} (t = {ti:.2f} s)" for i, ti in enumerate(t)]
        return t, _anchor(rows, start, path.csv.frame), labels
    circle = CirclePath(path.circle)
    circle.reset(start)
    period = 1.0 / path.circle.frequency + path.circle.ramp_time
    t = np.linspace(0.0, min(period, config.task.follow_duration), 200)
    poses = np.empty((t.size, 6))
    R = np.eye(3)
    for k, tk in enumerate(t):
        circle.sample(float(tk), poses[k, :3], R)
        poses[k, 3:] = Rotation.from_matrix(R).as_rotvec()
    return t, poses, [f"task.path.circle at t = {tk:.2f} s" for tk in t]


def planned_poses(config: Config) -> list[Planned]:
    """The poses of the run in order (see the module docstring)."""
    task = config.task
    start = np.asarray(task.start_pose_base, dtype=float)
    z_tool = Rotation.from_rotvec(start[3:]).as_matrix()[:, 2]
    deep = start.copy()
    deep[:3] += task.approach_max_distance * z_tool
    out = [Planned("task.start_pose_base", start),
           Planned("task.approach_max_distance (deepest approach point)", deep)]
    _, poses, labels = path_rows(config, start)
    out += [Planned(k, p, True) for k, p in zip(labels, poses, strict=True)]
    _, deep_poses, _ = path_rows(config, deep)
    out += [Planned(f"{k} (contact at the deepest approach point)", p)
            for k, p in zip(labels, deep_poses, strict=True)]
    end = poses[-1].copy()
    end[:3] -= task.retract_distance * Rotation.from_rotvec(end[3:]).as_matrix()[:, 2]
    out.append(Planned("task.retract_distance (end of the retract)", end, True))
    return out


def check_workspace(config: Config, planned: list[Planned]) -> Finding:
    """Every planned pose inside limits.workspace_min/max."""
    lo = np.asarray(config.limits.workspace_min)
    hi = np.asarray(config.limits.workspace_max)
    for p in planned:
        x = p.pose[:3]
        if not (np.all(x >= lo) and np.all(x <= hi)):
            axis = "xyz"[int(np.argmax(np.maximum(lo - x, x - hi)))]
            return Finding("workspace", FAIL, (
                f"[{x[0]:.3f}, {x[1]:.3f}, {x[2]:.3f}] m is outside the workspace box "
                f"limits.workspace_min/max ({axis} out of [{lo['xyz'.index(axis)]:.3f}, "
                f"{hi['xyz'.index(axis)]:.3f}] m)"), p.key)
    return Finding("workspace", PASS, "start, approach, path and retract inside the box")


def check_path_dynamics(config: Config) -> Finding:
    """Speed, angular speed and acceleration of the path's rows (finite differences)."""
    start = np.asarray(config.task.start_pose_base, dtype=float)
    t, poses, labels = path_rows(config, start)
    lim = config.limits
    dt = np.diff(t)
    v = np.linalg.norm(np.diff(poses[:, :3], axis=0), axis=1) / dt
    rot = Rotation.from_rotvec(poses[:, 3:])
    w = (rot[1:] * rot[:-1].inv()).magnitude() / dt
    if config.task.path.kind == "circle":  # the circle is smooth: its figures in closed form
        c = config.task.path.circle
        v = np.array([2.0 * math.pi * c.frequency * c.radius])
        a = np.array([(2.0 * math.pi * c.frequency) ** 2 * c.radius])
        labels, w = ["task.path.circle"] * 2, np.zeros(1)
    else:
        t_mid = 0.5 * (t[1:] + t[:-1])
        a = (np.abs(np.diff(v)) / np.diff(t_mid)) if v.size > 1 else np.zeros(0)
    for values, limit, what, key, unit in (
        (v, lim.max_tcp_speed, "speed", "limits.max_tcp_speed", "m/s"),
        (w, lim.max_tcp_angular_speed, "angular speed", "limits.max_tcp_angular_speed", "rad/s"),
        (a, lim.max_path_acceleration, "acceleration", "limits.max_path_acceleration",
         "m/s^2"),
    ):
        if values.size and float(values.max()) > limit:
            i = int(np.argmax(values))
            row = labels[min(i + 1, len(labels) - 1)]
            return Finding("path speed", FAIL, (
                f"path {what} {values[i]:.3g} {unit} over {key} ({limit:g} {unit}); slow the "
                "path down (more time between rows)"), row)
    return Finding("path speed", PASS, (
        f"path speed up to {v.max():.3f} m/s, acceleration up to "
        f"{(a.max() if a.size else 0.0):.3f} m/s^2"))


def check_tool_direction(config: Config) -> Finding:
    """The start tool's z axis pointing into the surface (not up)."""
    start = np.asarray(config.task.start_pose_base, dtype=float)
    z_tool = Rotation.from_rotvec(start[3:]).as_matrix()[:, 2]
    elevation = math.asin(max(-1.0, min(1.0, float(z_tool[2]))))
    if elevation > MAX_TOOL_ELEVATION + 1e-9:
        return Finding("tool direction", FAIL, (
            f"the tool z axis points {math.degrees(elevation):.0f} deg above the horizontal, "
            "away from the surface: the approach runs along the tool z (pointing straight "
            "down is the rotation vector [3.1416, 0, 0])"), "task.start_pose_base")
    return Finding("tool direction", PASS,
                   f"tool z {math.degrees(-elevation):.0f} deg below the horizontal")


def _reach_samples(planned: list[Planned]) -> list[Planned]:
    """The planned poses thinned to about one per REACH_STEP of travel.

    At most REACH_SAMPLES; start, deepest approach point and retract always kept. The
    re-anchored copies of the path are left out (the box check covers them).
    """
    keep = [p for p in planned if "(contact at the deepest" not in p.key]
    out = [keep[0]]
    for p in keep[1:-1]:
        last = out[-1].pose
        moved = np.linalg.norm(p.pose[:3] - last[:3])
        turned = (Rotation.from_rotvec(p.pose[3:]) * Rotation.from_rotvec(last[3:]).inv()
                  ).magnitude()
        if moved >= REACH_STEP or turned >= 0.1 or not p.tilt:
            out.append(p)
    out.append(keep[-1])
    if len(out) > REACH_SAMPLES:
        step = math.ceil(len(out) / REACH_SAMPLES)
        out = out[:2] + out[2:-1:step] + [out[-1]]
    return out


def reach_checker(config: Config) -> ReachChecker:
    """A :class:`ReachChecker` for the configured arm model, TCP and margins."""
    robot, lim = config.robot, config.limits
    kin = URKinematics(robot.model)
    kin.set_tcp(np.asarray(robot.tcp_offset_flange, dtype=float))
    margins = Margins(joint=lim.joint_limit_margin, singularity=lim.singularity_margin,
                      shoulder=lim.shoulder_singularity_margin)
    return ReachChecker(kin, margins)


def check_reach(config: Config, planned: list[Planned], q_seed=None) -> Finding:
    """IK over the sampled poses in order (see the module docstring).

    ``q_seed``: the arm's joints where the run starts from, when known (mock, or a connected
    robot).
    """
    checker = reach_checker(config)
    samples = _reach_samples(planned)
    poses = np.array([p.pose for p in samples])
    tilt = float(config.limits.max_tilt)
    model = checker.kin.spec.name.upper()
    tilts = [tilt if p.tilt else 0.0 for p in samples]
    problem = checker.sequence(poses, tilts, None if q_seed is None else np.asarray(q_seed))
    if problem is not None:
        tilted = (f" with the tool tilted {problem.tilt:.2f} rad (limits.max_tilt)"
                  if problem.tilt else "")
        return Finding("reach", FAIL, f"not reachable by the {model}{tilted}: {problem.reason}",
                       samples[problem.index].key)
    return Finding("reach", PASS, (
        f"{len(samples)} poses reachable by the {model} (tilt allowance {tilt:.2f} rad, "
        f"margins: joints {math.degrees(checker.margins.joint):.0f} deg, singularities "
        f"{math.degrees(checker.margins.singularity):.0f} deg / "
        f"{checker.margins.shoulder * 1e3:.0f} mm)"))


def precheck(config: Config, q_seed=None) -> list[Finding]:
    """All pre-connect checks, in order; see the module docstring.

    Raises nothing: a path that cannot be read is a fail of its own (``run`` reads it earlier
    and reports it there).
    """
    try:
        planned = planned_poses(config)
    except ValueError as exc:
        return [Finding("path", FAIL, str(exc), "task.path")]
    findings = [check_tool_direction(config), check_workspace(config, planned),
                check_path_dynamics(config)]
    if any(f.status == FAIL for f in findings):
        findings.append(Finding("reach", WARN, "not checked (fix the fails above first)"))
    else:
        findings.append(check_reach(config, planned, q_seed))
    return findings
