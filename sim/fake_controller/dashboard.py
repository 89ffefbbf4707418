"""The dashboard server (TCP 29999) of a fake controller: one request line -> one reply line.

Answers what ur_rtde's ``DashboardClient`` and ``RTDEControlInterface`` ask (PolyscopeVersion,
serial number, remote control, stop, ...) and the recovery commands an operator or a test uses
(power on/off, brake release, unlock protective stop, close safety popup, play). Replies follow
PolyScope 5's wording, which the client parses (``Stopped``, ``true``, a version ``d.d.d.d``).
"""

from __future__ import annotations

from collections.abc import Callable

from ur_surface.drivers.base import RobotMode, RuntimeState, SafetyBit
from ur_surface.robot_models import DEFAULT_MODEL, dashboard_name
from ur_surface_sim.fake_controller.controller import FakeRobot

WELCOME = b"Connected: Universal Robots Dashboard Server\n"
POLYSCOPE_VERSION = "URSoftware 5.15.0.0 (fake_controller)"
SERIAL_NUMBER = "20235500001"

_RUNTIME_NAMES = {
    RuntimeState.STOPPING: "STOPPING",
    RuntimeState.STOPPED: "STOPPED",
    RuntimeState.PLAYING: "PLAYING",
    RuntimeState.PAUSING: "PAUSING",
    RuntimeState.PAUSED: "PAUSED",
    RuntimeState.RESUMING: "RESUMING",
}


def _safety_name(bits: int) -> str:
    if bits & (SafetyBit.EMERGENCY_STOP | SafetyBit.ROBOT_EMERGENCY_STOP):
        return "ROBOT_EMERGENCY_STOP"
    if bits & SafetyBit.SYSTEM_EMERGENCY_STOP:
        return "SYSTEM_EMERGENCY_STOP"
    if bits & SafetyBit.PROTECTIVE_STOP:
        return "PROTECTIVE_STOP"
    if bits & SafetyBit.SAFEGUARD_STOP:
        return "SAFEGUARD_STOP"
    if bits & SafetyBit.FAULT:
        return "FAULT"
    return "NORMAL"


def _robot_model(robot: FakeRobot) -> str:
    """The simulated arm's model (``robot.model``) as the dashboard names it."""
    arm = getattr(robot.backend, "arm", None)
    return dashboard_name(getattr(arm, "model", DEFAULT_MODEL))


def _stop(robot: FakeRobot) -> str:
    """Stop a running or paused program."""
    if robot.program_running or robot.runtime_state == int(RuntimeState.PAUSED):
        robot.stop_program("dashboard stop")
        return "Stopped"
    return "Failed to execute: stop"


def _power_off(robot: FakeRobot) -> str:
    """Power the arm off."""
    robot.power_off()
    return "Powering off"


def _unlock_protective_stop(robot: FakeRobot) -> str:
    """Release a protective stop once the arm is at rest."""
    if robot.unlock_protective_stop():
        return "Protective stop releasing"
    return "Cannot unlock protective stop until the arm is at rest"


def _robot_mode(robot: FakeRobot) -> str:
    """The robot mode's name."""
    return f"Robotmode: {RobotMode(robot.sample.robot_mode).name}"


def _safety_mode(robot: FakeRobot) -> str:
    """The safety mode's name."""
    return f"Safetymode: {_safety_name(robot.sample.safety_status_bits)}"


def _safety_status(robot: FakeRobot) -> str:
    """The safety status's name (the same names as the safety mode)."""
    return f"Safetystatus: {_safety_name(robot.sample.safety_status_bits)}"


def _program_state(robot: FakeRobot) -> str:
    """The program's runtime state and the loaded program (always ur_rtde's)."""
    name = _RUNTIME_NAMES.get(RuntimeState(robot.runtime_state), "STOPPED")
    return f"{name} rtde_control"


def _running(robot: FakeRobot) -> str:
    """Whether a program runs."""
    return f"Program running: {str(robot.program_running).lower()}"


#: request (lower case) -> (reply, close the connection after); replies that read nothing
_FIXED_REPLIES: dict[str, tuple[str, bool]] = {
    "polyscopeversion": (POLYSCOPE_VERSION, False),
    "version": ("Version: 5.15.0", False),
    "get serial number": (SERIAL_NUMBER, False),
    "is in remote control": ("true", False),
    "pause": ("Failed to execute: pause", False),
    "play": ("Failed to execute: play", False),
    "power on": ("Powering on", False),
    "brake release": ("Brake releasing", False),
    "close safety popup": ("closing safety popup", False),
    "close popup": ("closing popup", False),
    "restart safety": ("Restarting safety", False),
    "get loaded program": ("Loaded program: <unnamed>", False),
    "isprogramsaved": ("true <unnamed>", False),
    "get operational mode": ("NONE", False),
    "quit": ("Disconnected", True),
    "shutdown": ("Shutting down", True),
}

#: request (lower case) -> the reply from the robot's state (the connection stays open)
_HANDLERS: dict[str, Callable[[FakeRobot], str]] = {
    "get robot model": _robot_model,
    "stop": _stop,
    "power off": _power_off,
    "unlock protective stop": _unlock_protective_stop,
    "robotmode": _robot_mode,
    "safetymode": _safety_mode,
    "safetystatus": _safety_status,
    "programstate": _program_state,
    "running": _running,
}


def answer(robot: FakeRobot, line: str) -> tuple[str, bool]:
    """Reply to one dashboard request; the bool says whether to close the connection after."""
    cmd = line.strip()
    low = cmd.lower()
    fixed = _FIXED_REPLIES.get(low)
    if fixed is not None:
        return fixed
    handler = _HANDLERS.get(low)
    if handler is not None:
        return handler(robot), False
    if low.startswith("popup"):
        return "showing popup", False
    if low.startswith("fake "):
        return _fake_command(robot, cmd[5:].strip()), False
    return f"could not understand: '{cmd}'", False


def _fake_command(robot: FakeRobot, text: str) -> str:
    """Test hooks only the fake has (a real dashboard answers "could not understand"):

    - ``fake fault KIND[,key=value...]``: inject a fault now (the ``--fault`` syntax without
      ``@T``), e.g. ``fake fault protective_stop``, ``fake fault speed_slider,magnitude=0.5``
      (the speed slider to 50 %), ``fake fault push,magnitude=-20,axis=2,duration=5`` (a hand
      pushes the tool tip towards the flange with 20 N for 5 s);
    - ``fake hand_move X Y Z RX RY RZ``: in teach mode, the tool is moved by hand to this pose
      (base frame, at the TCP).
    """
    from ur_surface_sim.fake_controller.faults import parse_fault

    word, _, rest = text.partition(" ")
    backend = robot.backend
    world = getattr(backend, "world", None)
    if word == "fault" and world is not None:
        head, comma, options = rest.strip().partition(",")
        try:
            fault = parse_fault(f"{head}@{world.t}{comma}{options}", backend.name)
        except ValueError as exc:
            return f"fake: {exc}"
        world.inject(fault)
        return f"fake: {fault.kind} injected at t={world.t:.3f} s"
    if word == "hand_move" and hasattr(backend, "hand_move"):
        try:
            pose = [float(v) for v in rest.split()]
        except ValueError:
            pose = []
        if len(pose) != 6:
            return "fake: hand_move expects six numbers X Y Z RX RY RZ"
        if backend.hand_move(pose):
            return "fake: moving by hand"
        return "fake: hand_move refused (teach mode is off, or the pose is out of reach)"
    return f"fake: unknown command {text!r}"
