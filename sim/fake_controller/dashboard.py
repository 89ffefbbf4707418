"""The dashboard server (TCP 29999) of a fake controller: one request line -> one reply line.

Answers what ur_rtde's ``DashboardClient`` and ``RTDEControlInterface`` ask (PolyscopeVersion,
serial number, remote control, stop, ...) and the recovery commands an operator or a test uses
(power on/off, brake release, unlock protective stop, close safety popup, play). Replies follow
PolyScope 5's wording, which the client parses (``Stopped``, ``true``, a version ``d.d.d.d``).
"""

from __future__ import annotations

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


def answer(robot: FakeRobot, line: str) -> tuple[str, bool]:
    """Reply to one dashboard request; the bool says whether to close the connection after."""
    cmd = line.strip()
    low = cmd.lower()
    if low == "polyscopeversion":
        return POLYSCOPE_VERSION, False
    if low == "version":
        return "Version: 5.15.0", False
    if low == "get serial number":
        return SERIAL_NUMBER, False
    if low == "get robot model":  # the simulated arm's model (robot.model)
        arm = getattr(robot.backend, "arm", None)
        return dashboard_name(getattr(arm, "model", DEFAULT_MODEL)), False
    if low == "is in remote control":
        return "true", False
    if low == "stop":
        if robot.program_running or robot.runtime_state == int(RuntimeState.PAUSED):
            robot.stop_program("dashboard stop")
            return "Stopped", False
        return "Failed to execute: stop", False
    if low == "pause":
        return "Failed to execute: pause", False
    if low == "play":
        return "Failed to execute: play", False
    if low == "power on":
        return "Powering on", False
    if low == "power off":
        robot.power_off()
        return "Powering off", False
    if low == "brake release":
        return "Brake releasing", False
    if low == "unlock protective stop":
        if robot.unlock_protective_stop():
            return "Protective stop releasing", False
        return "Cannot unlock protective stop until the arm is at rest", False
    if low == "close safety popup":
        return "closing safety popup", False
    if low == "close popup":
        return "closing popup", False
    if low.startswith("popup"):
        return "showing popup", False
    if low == "restart safety":
        return "Restarting safety", False
    if low == "robotmode":
        return f"Robotmode: {RobotMode(robot.sample.robot_mode).name}", False
    if low in ("safetymode", "safetystatus"):
        word = "Safetymode" if low == "safetymode" else "Safetystatus"
        return f"{word}: {_safety_name(robot.sample.safety_status_bits)}", False
    if low == "programstate":
        name = _RUNTIME_NAMES.get(RuntimeState(robot.runtime_state), "STOPPED")
        return f"{name} rtde_control", False
    if low == "running":
        return f"Program running: {str(robot.program_running).lower()}", False
    if low == "get loaded program":
        return "Loaded program: <unnamed>", False
    if low == "isprogramsaved":
        return "true <unnamed>", False
    if low == "get operational mode":
        return "NONE", False
    if low == "is in remote control":
        return "true", False
    if low.startswith("fake "):
        return _fake_command(robot, cmd[5:].strip()), False
    if low == "quit":
        return "Disconnected", True
    if low == "shutdown":
        return "Shutting down", True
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
