"""The RTDE driver's commands besides the stream: moveL (waited for) and the set-up calls."""

from __future__ import annotations

import time

import numpy as np

from ur_surface.drivers.base import (
    SAFETY_STOP_BITS,
    DriverError,
    RobotState,
    RobotStatusBit,
    RuntimeState,
)
from ur_surface.drivers.rtde_messages import captured_fd2

__all__ = ["RTDECommands"]


class RTDECommands:
    """moveL and the set-up commands of :class:`~ur_surface.drivers.rtde.RTDEDriver`.

    A mixin of that class alone: it uses the driver's control interface (``_control``), its
    call wrapper and link checks (``_call``, ``_check_connected``, ``script_running``), its
    watchdog and state hooks (``_arm_watchdog``, ``_kick_watchdog``, ``_read_state``,
    ``_servo_stop``) and its ``host`` and ``move_timeout``.
    """

    def _move_l(self, pose_base: np.ndarray, speed: float, acceleration: float) -> bool:
        """moveL, started asynchronously and waited for here while the watchdog is kicked.

        A blocking moveL would send nothing for the whole move, and the robot-side watchdog
        would stop the program. Every period the wait reads the state: a safety stop
        (protective, safeguard, emergency), a program that no longer plays or a control script
        that stopped ends it at once, with False (the caller reads the state and names the
        stop); nothing more is sent to a stopped script. A move still running after
        ``move_timeout`` is stopped and raises :class:`DriverError`.
        """
        c = self._control
        if not self.script_running():
            self._check_connected()
            return False
        if not self._arm_watchdog():  # the script stopped since the check above
            return False
        if not self._call(c.moveL, pose_base.tolist(), speed, acceleration, True):
            self._check_connected()
            return False
        t_end = time.monotonic() + self.move_timeout
        state = RobotState()
        while True:
            t = c.initPeriod()
            self._read_state(state)  # a lost or stalled link raises here, mid-move
            if not _free_to_move(state) or not self.script_running():
                return False
            with captured_fd2():  # a stop between the check above and these calls: no print
                self._kick_watchdog()
                running = self._call(c.getAsyncOperationProgressEx).isAsyncOperationRunning()
            if not running:
                break
            if time.monotonic() > t_end:
                self._servo_stop(10.0)
                raise DriverError(f"moveL did not finish within {self.move_timeout} s")
            c.waitPeriod(t)
        self._check_connected()
        self._read_state(state)
        return _free_to_move(state)

    def _script_or_skip(self) -> bool:
        """False when the control script is not running: a set-up command is then skipped.

        It could not run, and ur_rtde would print for it; the caller's next state read shows
        why (a stop, a stopped program) and the loop names it.
        """
        if self.script_running():
            return True
        self._check_connected()
        return False

    def _zero_ft_sensor(self) -> None:
        if self._script_or_skip() and not self._call(self._control.zeroFtSensor):
            self._check_connected()
            raise DriverError(f"zeroFtSensor was refused by the robot at {self.host}")

    def _set_tcp(self, tcp_offset_flange: np.ndarray) -> None:
        if self._script_or_skip() and not self._call(
            self._control.setTcp, tcp_offset_flange.tolist()
        ):
            self._check_connected()
            raise DriverError(f"setTcp was refused by the robot at {self.host}")

    def _set_payload(self, mass: float, cog_flange: np.ndarray) -> None:
        if self._script_or_skip() and not self._call(
            self._control.setPayload, mass, cog_flange.tolist()
        ):
            self._check_connected()
            raise DriverError(f"setPayload was refused by the robot at {self.host}")


def _free_to_move(state: RobotState) -> bool:
    """The program plays and no safety stop holds the arm (per the state just read)."""
    return bool(
        state.runtime_state == int(RuntimeState.PLAYING)
        and not (state.safety_status_bits & int(SAFETY_STOP_BITS))
        and state.robot_status_bits & int(RobotStatusBit.PROGRAM_RUNNING)
    )
