"""The control script stops between the driver's check and its call (a protective stop during
moveL or the stop): ur_rtde then prints "RTDE control script is not running!" itself, straight
to descriptor 2. The driver runs such calls (the stop path, arming the watchdog) with descriptor
2 captured, so the user sees the tool's one line about the stop, not ur_rtde's; a watchdog
refused by a script that stopped ends the move as that stop, not as an exception."""

from __future__ import annotations

import os

from ur_surface.drivers.rtde import RTDEDriver

NOT_RUNNING = b"RTDEControlInterface: RTDE control script is not running!\n"


class RacingControl:
    """isProgramRunning says yes; by the time a command arrives the script has stopped."""

    def __init__(self) -> None:
        self.calls: list[str] = []

    def isConnected(self) -> bool:  # noqa: N802 - ur_rtde's names
        return True

    def isProgramRunning(self) -> bool:  # noqa: N802
        return True

    def _refused(self, name: str) -> bool:
        self.calls.append(name)
        os.write(2, NOT_RUNNING)
        return False

    def servoStop(self, deceleration: float) -> bool:  # noqa: N802
        return self._refused("servoStop")

    def stopScript(self) -> bool:  # noqa: N802
        return self._refused("stopScript")


class Receive:
    def isConnected(self) -> bool:  # noqa: N802
        return True


def racing_driver() -> tuple[RTDEDriver, RacingControl]:
    driver = RTDEDriver.__new__(RTDEDriver)  # no connection: only the stop path is exercised
    control = RacingControl()
    driver._control, driver._receive, driver.lost_reason = control, Receive(), ""
    driver.host = "192.0.2.1"
    driver._link_alive = lambda: True
    return driver, control


def test_a_script_stopped_after_the_check_prints_nothing_on_the_stop_path(capfd) -> None:
    driver, control = racing_driver()
    driver._servo_stop(10.0)
    driver._stop_script()
    assert control.calls == ["servoStop", "stopScript"]
    assert "not running" not in capfd.readouterr().err


class StoppingControl(RacingControl):
    """The script runs at the driver's check and has stopped when setWatchdog arrives."""

    def __init__(self) -> None:
        super().__init__()
        self.running = True

    def isProgramRunning(self) -> bool:  # noqa: N802
        return self.running

    def setWatchdog(self, frequency: float) -> bool:  # noqa: N802
        self.running = False
        return self._refused("setWatchdog")

    def moveL(self, *args) -> bool:  # noqa: N802
        raise AssertionError("moveL sent to a stopped script")


def test_a_stop_before_the_watchdog_is_armed_ends_the_move_as_a_stop(capfd) -> None:
    # the protective stop at 1 s of the fake (test_move_stops.py) can land here: the move
    # returns False (the loop then reads the state and names the stop), not a DriverError
    from types import SimpleNamespace

    import numpy as np

    driver, _ = racing_driver()
    control = driver._control = StoppingControl()
    driver.servo = SimpleNamespace(watchdog_min_frequency=10.0)
    driver.watchdog_armed = False
    assert driver._move_l(np.zeros(6), 0.1, 0.5) is False
    assert control.calls == ["setWatchdog"] and not driver.watchdog_armed
    assert "not running" not in capfd.readouterr().err
