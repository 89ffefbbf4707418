"""What ``ur-surface check`` judges on a connected robot, from a read-only snapshot.

:class:`RobotSnapshot` is everything read (:mod:`ur_surface.preflight.probe` fills it from a UR
controller over RTDE and the dashboard, or from the mock); :func:`robot_findings` turns it into
pass / warn / fail lines. Nothing here talks to a robot.

Thresholds and their sources:

- F/T at rest: the e-series sensor's precision is 3.5 N in force and 0.2 N m in torque (UR5e
  datasheet; UR3e 1.0 N / 0.1 N m, UR10e/16e 5.5 N / 0.2 N m): a noise standard deviation above
  that fails, above a third of it warns. A drift above :data:`DRIFT_WARN` over the 2 s window
  warns (the sensor drifts with temperature: zero it right before contact, as ``run`` does). A
  reading that does not change at all over the window fails (a live sensor is never that quiet).
- TCP: ``run`` sets the config's TCP at start, so a different TCP in the robot's installation
  warns (make sure the config's is the tool's); the comparison is made through the nominal model
  (:mod:`ur_surface.kinematics`), whose calibration error is a few millimetres: differences
  under :data:`TCP_TOLERANCE` pass.
- Payload: ``run`` sends ``robot.payload_mass`` / ``robot.payload_cog_flange`` at start; a
  robot whose payload differs from the config's by more than :data:`PAYLOAD_TOLERANCE` fails:
  one of the two is not the tool (the difference's weight leaks into the force reading as the
  tool tilts). With ``robot.payload_mass`` null ``run`` sends nothing and the robot's
  installation payload is the one in use, as for any program on the arm: that passes, with its
  value (the F/T offset at rest warns when a large part of the tool's weight is uncompensated).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from ur_surface.drivers.base import RobotMode, RuntimeState
from ur_surface.kinematics import URKinematics, pose_to_se3
from ur_surface.preflight.findings import FAIL, PASS, WARN, Finding

#: [N], [N m]: F/T precision of the e-series (UR5e datasheet)
FT_PRECISION = (3.5, 0.2)
DRIFT_WARN = 1.0  #: [N] change of the mean force over the window that warns
OFFSET_WARN = 25.0  #: [N] un-zeroed force magnitude at rest that warns
TCP_TOLERANCE = (0.005, math.radians(2.0))  #: [m], [rad]
PAYLOAD_TOLERANCE = (0.1, 0.01)  #: [kg], [m]
SAFETY_MODE_NAMES = {1: "NORMAL", 2: "REDUCED", 3: "PROTECTIVE_STOP", 4: "RECOVERY",
                     5: "SAFEGUARD_STOP", 6: "SYSTEM_EMERGENCY_STOP", 7: "ROBOT_EMERGENCY_STOP",
                     8: "VIOLATION", 9: "FAULT", 10: "VALIDATE_JOINT_ID",
                     11: "UNDEFINED_SAFETY_MODE", 12: "AUTOMATIC_MODE_SAFEGUARD_STOP",
                     13: "SYSTEM_THREE_POSITION_ENABLING_STOP"}


@dataclass
class RobotSnapshot:
    """A read-only look at the robot.

    Status words, joints, TCP, payload, and the F/T reading over a window at rest (``forces``
    (N, 6) [N, N m], base axes; ``times`` (N,) [s]).
    """

    robot_mode: int = int(RobotMode.RUNNING)
    safety_mode: int = 1
    runtime_state: int = int(RuntimeState.STOPPED)
    remote_control: bool | None = None  #: None: not asked (loopback) or no answer
    version: str = ""  #: PolyScope version, e.g. "5.15.0.0" ("" unknown)
    model: str = ""  #: the dashboard's "get robot model" answer ("" unknown)
    q: np.ndarray = field(default_factory=lambda: np.zeros(6))
    tcp_pose_base: np.ndarray = field(default_factory=lambda: np.zeros(6))
    payload_mass: float = math.nan  #: [kg]
    payload_cog_flange: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    speed_scaling: float = 1.0
    target_speed_fraction: float = 1.0
    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))


def _mode_findings(s: RobotSnapshot) -> list[Finding]:
    out = []
    mode = RobotMode(s.robot_mode).name if s.robot_mode in RobotMode._value2member_map_ else str(
        s.robot_mode)
    if s.robot_mode == int(RobotMode.RUNNING):
        out.append(Finding("robot mode", PASS, "RUNNING (powered, brakes released)"))
    else:
        out.append(Finding("robot mode", FAIL, f"{mode}: power the arm on and release the "
                           "brakes on the teach pendant"))
    safety = SAFETY_MODE_NAMES.get(s.safety_mode, str(s.safety_mode))
    if s.safety_mode == 1:
        out.append(Finding("safety mode", PASS, "NORMAL"))
    else:
        out.append(Finding("safety mode", FAIL, f"{safety}: clear it on the teach pendant "
                           "(a reduced mode slows every motion)"))
    if s.runtime_state == int(RuntimeState.PLAYING):
        out.append(Finding("program", WARN, "a program is playing: run stops it to upload "
                           "ur_rtde's control script"))
    else:
        state = RuntimeState(s.runtime_state).name if s.runtime_state in range(6) else "?"
        out.append(Finding("program", PASS, f"{state}: run uploads ur_rtde's control script"))
    if s.remote_control is False:
        out.append(Finding("remote control", FAIL, "the robot is in local control: switch it "
                           "to Remote Control on the teach pendant"))
    elif s.remote_control is None:
        out.append(Finding("remote control", PASS, "not required for this address"))
    else:
        out.append(Finding("remote control", PASS, "on"))
    return out


def _version_finding(s: RobotSnapshot, frequency: int) -> Finding:
    if s.version == "mock":
        return Finding("controller", PASS, "the mock (no controller)")
    m = re.search(r"(\d+)\.(\d+)\.(\d+)", s.version)
    if not m:
        return Finding("controller", WARN, f"version unknown ({s.version!r})")
    major, minor = int(m.group(1)), int(m.group(2))
    text = f"PolyScope {m.group(0)}"
    if major < 5 and frequency == 500:
        return Finding("controller", FAIL, f"{text} is a CB3 controller (125 Hz): set "
                       "robot.frequency: 125", "robot.frequency")
    if major >= 5 and minor < 9:
        return Finding("controller", WARN, f"{text}: no ft_raw_wrench before 5.9 (the raw "
                       "force is not logged)")
    return Finding("controller", PASS, text)


def _model_finding(s: RobotSnapshot, model: str) -> Finding:
    digits = re.sub(r"\D", "", s.model)
    if not digits:
        return Finding("robot model", PASS, f"{model} (the robot did not say)")
    if re.sub(r"\D", "", model) != digits:
        return Finding("robot model", FAIL, f"the robot is a {s.model.strip()}, the config "
                       f"says {model}", "robot.model")
    return Finding("robot model", PASS, f"{s.model.strip()} ({model})")


def tcp_finding(s: RobotSnapshot, kin: URKinematics, tcp_config: np.ndarray) -> Finding:
    """The robot's active TCP against ``robot.tcp_offset_flange``.

    The active TCP is found from the robot's joints and its TCP pose, through the nominal model.
    """
    flange = kin.fk(s.q)[0]
    tcp_robot = flange.actInv(pose_to_se3(s.tcp_pose_base))
    tcp_cfg = pose_to_se3(tcp_config)
    diff = tcp_cfg.actInv(tcp_robot)
    dp = float(np.linalg.norm(diff.translation))
    dr = float(np.linalg.norm(np.asarray(_log3(diff.rotation))))
    robot_xyz = ", ".join(f"{v:.3f}" for v in np.round(tcp_robot.translation, 3) + 0.0)
    if dp <= TCP_TOLERANCE[0] and dr <= TCP_TOLERANCE[1]:
        return Finding("TCP", PASS, f"the robot's TCP matches robot.tcp_offset_flange "
                       f"({dp * 1e3:.1f} mm, {math.degrees(dr):.1f} deg apart)")
    return Finding("TCP", WARN, (
        f"the robot's active TCP is about [{robot_xyz}] m, {dp * 1e3:.0f} mm and "
        f"{math.degrees(dr):.0f} deg from robot.tcp_offset_flange; run sets the config's: "
        "make sure it is the tool's"), "robot.tcp_offset_flange")


def _log3(R: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    return pin.log3(R)


def payload_finding(s: RobotSnapshot, mass: float | None, cog: np.ndarray | None) -> Finding:
    """The robot's payload against robot.payload_mass / payload_cog_flange."""
    if not math.isfinite(s.payload_mass):
        return Finding("payload", WARN, "the robot did not report its payload")
    robot = f"{s.payload_mass:.2f} kg at {np.round(s.payload_cog_flange, 3).tolist()} m"
    if mass is None:
        return Finding("payload", PASS, f"{robot}, the robot's installation (robot.payload_mass "
                       "null: run keeps it)")
    dm = abs(s.payload_mass - mass)
    dc = float(np.linalg.norm(s.payload_cog_flange - cog)) if cog is not None else 0.0
    if dm > PAYLOAD_TOLERANCE[0] or dc > PAYLOAD_TOLERANCE[1]:
        return Finding("payload", FAIL, (
            f"the robot's payload is {robot}, the config's {mass:.2f} kg at "
            f"{np.round(cog, 3).tolist() if cog is not None else '?'} m ({dm:.2f} kg, "
            f"{dc * 1e3:.0f} mm apart): weigh the tool and set both to it (a payload error "
            "leaks its weight into the force reading as the tool tilts)"), "robot.payload_mass")
    return Finding("payload", PASS, f"{robot}, as configured")


def ft_findings(s: RobotSnapshot) -> list[Finding]:
    """Noise, offset, drift and liveness of the F/T reading over the window at rest."""
    f = s.forces
    if f.shape[0] < 10:
        return [Finding("F/T at rest", FAIL, f"only {f.shape[0]} samples read")]
    span = float(s.times[-1] - s.times[0]) if s.times.size else 0.0
    if np.all(f == f[0]):
        return [Finding("F/T at rest", FAIL, (
            f"the reading did not change over {span:.1f} s (frozen): check the sensor and the "
            "tool connector"))]
    std = f.std(axis=0)
    noise_f, noise_t = float(std[:3].max()), float(std[3:].max())
    offset = float(np.linalg.norm(f[:, :3].mean(axis=0)))
    k = max(1, f.shape[0] // 10)
    drift = float(np.linalg.norm(f[-k:, :3].mean(axis=0) - f[:k, :3].mean(axis=0)))
    text = (f"noise {noise_f:.2f} N / {noise_t:.3f} N m (std), offset {offset:.1f} N, "
            f"drift {drift:.2f} N over {span:.1f} s")
    if noise_f > FT_PRECISION[0] or noise_t > FT_PRECISION[1]:
        return [Finding("F/T at rest", FAIL, f"{text}: noisier than the sensor's precision "
                        f"({FT_PRECISION[0]} N / {FT_PRECISION[1]} N m): is the arm at rest?")]
    if noise_f > FT_PRECISION[0] / 3 or noise_t > FT_PRECISION[1] / 3:
        return [Finding("F/T at rest", WARN, f"{text}: noisy (vibration nearby?)")]
    if drift > DRIFT_WARN:
        return [Finding("F/T at rest", WARN, f"{text}: drifting (a sensor still warming up: "
                        "wait, run zeroes it before contact)")]
    if offset > OFFSET_WARN:
        return [Finding("F/T at rest", WARN, f"{text}: large offset before zeroing (a load on "
                        "the tool, or a payload error)")]
    return [Finding("F/T at rest", PASS, text)]


def speed_finding(s: RobotSnapshot) -> Finding:
    """The speed slider and the speed scaling at 100 %."""
    low = min(s.speed_scaling, s.target_speed_fraction)
    if low < 0.999:
        return Finding("speed slider", FAIL, (
            f"speed at {low * 100:.0f} % (speed_scaling {s.speed_scaling:.2f}, slider "
            f"{s.target_speed_fraction:.2f}): set the slider to 100 % (servoL would lag and the "
            "admittance would run slower than it computes)"))
    return Finding("speed slider", PASS, "100 %")


def robot_findings(s: RobotSnapshot, config, kin: URKinematics) -> list[Finding]:
    """All robot-side findings of ``check`` (the reach check is the caller's)."""
    robot = config.robot
    mass, cog = robot.payload_mass, robot.payload_cog_flange
    return [
        *_mode_findings(s),
        _version_finding(s, int(robot.frequency)),
        _model_finding(s, robot.model),
        tcp_finding(s, kin, np.asarray(robot.tcp_offset_flange, dtype=float)),
        payload_finding(s, mass, None if cog is None else np.asarray(cog, dtype=float)),
        *ft_findings(s),
        speed_finding(s),
    ]
