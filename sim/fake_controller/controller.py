"""One fake UR e-series controller: program state, status words, watchdog, variable store.

A :class:`FakeRobot` is what sits behind one robot address. It owns

- the variable store: every RTDE output variable by name (filled from the arm each cycle) and every
  input the clients wrote (registers), one dict shared by all RTDE connections of this robot;
- the program: ``runtime_state`` (STOPPED -> PLAYING on upload, PAUSED on a protective stop,
  STOPPED on stop-script / dashboard stop / watchdog), and the emulated ur_rtde control script;
- the robot-side RTDE watchdog armed by ``setWatchdog``: if no input package updates the watched
  register within ``1 / min_frequency``, the action of the uploaded script's
  ``rtde_set_watchdog`` is taken (ur_rtde uses "stop": the program stops and the arm is brought to
  rest, as a real controller does);
- ``robot_mode``, ``safety_status_bits``, ``safety_mode``, ``robot_status_bits`` derived from the
  arm (the sim world raises protective / emergency stops) and the program.

It knows no sockets (:mod:`ur_surface_sim.fake_controller.server` moves the bytes) and no physics
(the
:class:`~ur_surface_sim.fake_controller.backend.RobotBackend` does).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ur_surface.drivers.base import RobotMode, RobotStatusBit, RuntimeState, SafetyBit
from ur_surface_sim.fake_controller.backend import ArmSample, RobotBackend
from ur_surface_sim.fake_controller.script import ControlScript, ScriptInfo
from ur_surface_sim.fake_controller.variables import OUTPUT_TYPES, TYPE_WIDTH

#: safety_mode values (UR) for the stops the fake reports
SAFETY_MODE_NORMAL = 1
SAFETY_MODE_PROTECTIVE_STOP = 3
SAFETY_MODE_SAFEGUARD_STOP = 5
SAFETY_MODE_ROBOT_EMERGENCY_STOP = 7
SAFETY_MODE_FAULT = 9

#: joint_mode value of a running joint
JOINT_MODE_RUNNING = 253

_PAUSING_BITS = SafetyBit.PROTECTIVE_STOP | SafetyBit.SAFEGUARD_STOP
_STOPPING_BITS = (
    SafetyBit.EMERGENCY_STOP
    | SafetyBit.ROBOT_EMERGENCY_STOP
    | SafetyBit.SYSTEM_EMERGENCY_STOP
    | SafetyBit.FAULT
    | SafetyBit.VIOLATION
)


def _zero(type_name: str) -> object:
    width = TYPE_WIDTH[type_name]
    scalar: object = 0.0 if "D" in type_name and type_name != "UINT8" else 0
    if type_name == "BOOL":
        scalar = False
    return (scalar,) * width if width > 1 else scalar


class FakeRobot:
    """The controller of one simulated arm (see the module docstring).

    ``program_start_delay`` [s] is how long a program takes from upload to PLAYING (a real
    controller compiles it first). ``log`` gets one line per notable event.
    """

    def __init__(
        self,
        address: str,
        backend: RobotBackend,
        *,
        program_start_delay: float = 0.02,
        log: Callable[[str], None] = print,
    ) -> None:
        self.address = address
        self.backend = backend
        self.log = log
        self.program_start_delay = program_start_delay
        self.store: dict[str, object] = {n: _zero(t) for n, t in OUTPUT_TYPES.items()}
        self.store.update(
            joint_mode=(JOINT_MODE_RUNNING,) * 6,
            actual_main_voltage=48.0,
            actual_robot_voltage=48.0,
            joint_temperatures=(35.0,) * 6,
            payload=1.0,
            tool_mode=0,
        )
        self.sample = ArmSample()
        self.script: ControlScript | None = None
        self.runtime_state = int(RuntimeState.STOPPED)
        self._pending_program: tuple[str, float] | None = None
        self._stopping_cycles = 0
        # watchdog
        self.watchdog_period = 0.0  #: [s]; 0 = not armed
        self.watchdog_action = "stop"
        self.watchdog_key = "input_int_register_0"
        self._last_watch_update = 0.0
        self.watchdog_fired = 0  #: how many times the watchdog fired
        self.now = 0.0  #: controller time [s] (world time)
        #: True once the link to this controller is cut (the world's connection_lost fault)
        self.connection_lost: Callable[[], bool] = lambda: False
        self.refresh()

    # program --------------------------------------------------------------------------------
    def load_program(self, text: str) -> None:
        """A program arrived on the script port: stop the running one, start it shortly."""
        if self.script is not None and self.script.running:
            self.stop_program("a new program was sent")
        self._pending_program = (text, self.now + self.program_start_delay)

    def stop_program(self, why: str) -> None:
        """End the running program (runtime_state STOPPING then STOPPED); the arm comes to rest."""
        if self.script is not None and self.script.running:
            self.script.stop()
            self.log(f"{self.address}: program stopped ({why})")
        self.watchdog_period = 0.0
        self.backend.program_stopped(why)
        if self.runtime_state != int(RuntimeState.STOPPED):
            self.runtime_state = int(RuntimeState.STOPPING)
            self._stopping_cycles = 2

    def _start_program(self, text: str) -> None:
        info = ScriptInfo.parse(text)
        if not self.backend.program_started():
            self.log(f"{self.address}: program not started: the arm is held by a stop")
            return
        self.script = ControlScript(info, self.store, self.backend, self.arm_watchdog, self.log)
        self.watchdog_key = f"input_int_register_{info.register_offset}"
        self.runtime_state = int(RuntimeState.PLAYING)
        self.sample.arm_runtime_state = self.runtime_state  # the arm's view until next read
        kind = "ur_rtde control script" if info.is_rtde_control else "program"
        self.log(
            f"{self.address}: {kind} playing ({len(text)} bytes, realtime commands "
            f"{sorted(info.realtime)}, register offset {info.register_offset})"
        )

    @property
    def program_running(self) -> bool:
        return self.runtime_state == int(RuntimeState.PLAYING)

    # watchdog -------------------------------------------------------------------------------
    def arm_watchdog(self, min_frequency: float, action: str) -> None:
        """``rtde_set_watchdog(register, min_frequency, action)`` of the control script."""
        if not (min_frequency > 0.0 and math.isfinite(min_frequency)):
            self.watchdog_period = 0.0
            return
        self.watchdog_period = 1.0 / min_frequency
        self.watchdog_action = action
        self._last_watch_update = self.now
        self.log(f"{self.address}: watchdog armed, {min_frequency:g} Hz, action {action}")

    def on_input(self, names: frozenset[str]) -> None:
        """An RTDE input package with these fields arrived (kicks the watchdog if watched)."""
        if self.watchdog_key in names:
            self._last_watch_update = self.now

    def _check_watchdog(self) -> None:
        if self.watchdog_period <= 0.0 or not self.program_running:
            return
        if self.now - self._last_watch_update <= self.watchdog_period:
            return
        self.watchdog_fired += 1
        late = self.now - self._last_watch_update
        self.log(
            f"{self.address}: RTDE watchdog: {self.watchdog_key} not updated for {late:.3f} s "
            f"(limit {self.watchdog_period:.3f} s) -> {self.watchdog_action}"
        )
        if self.watchdog_action == "stop":
            self.stop_program("RTDE watchdog")
        elif self.watchdog_action == "pause":
            self.backend.stop(10.0)
            self.runtime_state = int(RuntimeState.PAUSED)
            self.watchdog_period = 0.0
        else:
            self.watchdog_period = 0.0

    # dashboard-level actions ----------------------------------------------------------------
    def unlock_protective_stop(self) -> bool:
        return self.backend.unlock_protective_stop()

    def power_off(self) -> None:
        """Dashboard ``power off``: the program stops (the sim arm has no power-up sequence)."""
        self.stop_program("power off")

    # one controller cycle -------------------------------------------------------------------
    def cycle(self, now: float) -> None:
        """Before the world steps: program state, safety reaction, watchdog, one script cycle."""
        self.now = now
        if self._stopping_cycles:
            self._stopping_cycles -= 1
            if self._stopping_cycles == 0:
                self.runtime_state = int(RuntimeState.STOPPED)
        if self._pending_program is not None and now >= self._pending_program[1]:
            text = self._pending_program[0]
            self._pending_program = None
            self._start_program(text)
        self._react_to_safety()
        self._check_watchdog()
        if self.store.get("speed_slider_mask") == 1:  # an RTDE client moved the speed slider
            self.store["speed_slider_mask"] = 0  # (ur_rtde's RTDEIOInterface.setSpeedSlider)
            setter = getattr(self.backend, "set_speed_slider", None)
            if setter is not None:
                setter(float(self.store.get("speed_slider_fraction", 1.0)))
        if self.script is not None and self.program_running:
            self.script.cycle()
            if not self.script.running:
                self.log(f"{self.address}: program stopped (stop script command)")
                self.stop_program("stop script command")

    def _react_to_safety(self) -> None:
        bits = self.sample.safety_status_bits
        if not self.program_running:
            return
        if bits & _STOPPING_BITS or self.sample.robot_mode != int(RobotMode.RUNNING):
            self.stop_program("safety stop")
        elif self.sample.arm_runtime_state == int(RuntimeState.STOPPED):
            self.stop_program("stopped by the arm (runtime error)")
        elif bits & _PAUSING_BITS:
            self.runtime_state = int(RuntimeState.PAUSED)
            self.watchdog_period = 0.0
            self.log(f"{self.address}: protective/safeguard stop: program paused")

    def refresh(self) -> None:
        """After the world stepped: copy the arm's state and the status words into the store."""
        s, st = self.sample, self.store
        self.backend.read(s)
        st["timestamp"] = self.now
        st["actual_q"] = s.q.tolist()
        st["actual_qd"] = s.qd.tolist()
        st["target_q"] = s.target_q.tolist()
        st["target_qd"] = s.target_qd.tolist()
        st["actual_TCP_pose"] = s.tcp_pose_base.tolist()
        st["actual_TCP_speed"] = s.tcp_speed_base.tolist()
        st["target_TCP_pose"] = s.target_tcp_pose_base.tolist()
        st["target_TCP_speed"] = s.target_tcp_speed_base.tolist()
        st["actual_TCP_force"] = s.tcp_force_base.tolist()
        st["ft_raw_wrench"] = s.ft_raw_wrench.tolist()
        st["tcp_force_scalar"] = float(np.linalg.norm(s.tcp_force_base[:3]))
        st["robot_mode"] = s.robot_mode
        st["speed_scaling"] = st["target_speed_fraction"] = s.speed_scaling
        payload = getattr(self.backend, "payload", None)
        if payload is not None:
            st["payload"] = payload.mass
            st["payload_cog"] = payload.cog_flange.tolist()
        st["safety_status_bits"] = s.safety_status_bits
        st["safety_mode"] = st["safety_status"] = _safety_mode(s.safety_status_bits)
        st["runtime_state"] = self.runtime_state
        bits = 0
        if s.robot_mode in (int(RobotMode.RUNNING), int(RobotMode.IDLE), int(RobotMode.POWER_ON)):
            bits |= int(RobotStatusBit.POWER_ON)
        if self.program_running:
            bits |= int(RobotStatusBit.PROGRAM_RUNNING)
        st["robot_status_bits"] = bits


def _safety_mode(bits: int) -> int:
    if bits & (SafetyBit.EMERGENCY_STOP | SafetyBit.ROBOT_EMERGENCY_STOP):
        return SAFETY_MODE_ROBOT_EMERGENCY_STOP
    if bits & SafetyBit.PROTECTIVE_STOP:
        return SAFETY_MODE_PROTECTIVE_STOP
    if bits & SafetyBit.SAFEGUARD_STOP:
        return SAFETY_MODE_SAFEGUARD_STOP
    if bits & (SafetyBit.FAULT | SafetyBit.VIOLATION):
        return SAFETY_MODE_FAULT
    return SAFETY_MODE_NORMAL
