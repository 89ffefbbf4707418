"""The RTDE driver through the real ur_rtde client against the fake controller (end to end).

Each test starts the fake in its own process (the ``fake_robot`` fixture of tests/conftest.py);
faults are scheduled in world time, which starts when the fake is ready.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from ur_surface.drivers.base import (
    RobotState,
    RobotStatusBit,
    RuntimeState,
    SafetyBit,
    ServoSettings,
)
from ur_surface.drivers.rtde import RTDEDriver

SERVO = ServoSettings(frequency=500.0, lookahead_time=0.1, gain=300.0, watchdog_min_frequency=10.0)


def stream(driver: RTDEDriver, state: RobotState, target: np.ndarray, ticks: int,
           step_base: np.ndarray) -> list[bool]:
    """servoL ``ticks`` targets moving by ``step_base`` (3,) [m] per tick; the return values."""
    results = []
    for _ in range(ticks):
        driver.init_period()
        driver.read_state(state)
        target[:3] += step_base
        results.append(driver.servo_l(target))
        driver.kick_watchdog()
        driver.wait_period()
    return results


def test_connect_move_zero_and_stream_servol(fake_robot) -> None:
    with RTDEDriver(fake_robot.host, SERVO) as d:
        s = RobotState()
        d.read_state(s)
        assert s.runtime_state == RuntimeState.PLAYING
        assert s.robot_status_bits & RobotStatusBit.PROGRAM_RUNNING
        assert s.safety_status_bits == SafetyBit.NORMAL
        time.sleep(0.5)  # the application prepares: the watchdog is not armed yet
        assert not d.watchdog_armed
        d.read_state(s)
        assert s.runtime_state == RuntimeState.PLAYING  # still running, not stopped under us
        d.zero_ft_sensor()
        d.read_state(s)
        assert np.linalg.norm(s.tcp_force_base[:3]) < 3.0  # bias removed, noise left
        start = s.tcp_pose_base.copy()
        up = start.copy()
        up[2] += 0.01
        assert d.move_l(up, 0.1, 0.5)
        assert d.watchdog_armed and fake_robot.wait_for_log("watchdog armed, 10 Hz")
        d.read_state(s)
        np.testing.assert_allclose(s.tcp_pose_base[:3], up[:3], atol=1e-4)
        t0 = s.timestamp
        target = s.tcp_pose_base.copy()
        ok = stream(d, s, target, 750, np.array([2e-5, 0.0, 0.0]))  # 1.5 s at 10 mm/s
        assert all(ok), f"servoL refused from tick {ok.index(False)}:\n{fake_robot.log()[-2000:]}"
        assert s.timestamp - t0 > 0.5  # the controller clock advanced while we streamed
        # the arm tracks the moving target with the lookahead lag (~0.1-0.15 s at 10 mm/s)
        lag = target[0] - s.tcp_pose_base[0]
        assert 0.0 < lag < 0.004
        assert "RTDE watchdog" not in fake_robot.log()
    assert fake_robot.wait_for_log("program stopped (stop script command)")


@pytest.mark.fake_robot(faults=["protective_stop@2.5"])
def test_protective_stop_makes_servol_return_false(fake_robot) -> None:
    with RTDEDriver(fake_robot.host, SERVO) as d:
        s = RobotState()
        d.read_state(s)
        target = s.tcp_pose_base.copy()
        ok = stream(d, s, target, 3000, np.zeros(3))  # at most 6 s; the stop comes at 2.5 s
        assert True in ok and False in ok
        first_refusal = ok.index(False)
        assert all(ok[:first_refusal]) and not any(ok[first_refusal:])  # latched
        d.read_state(s)
        assert s.safety_status_bits & SafetyBit.PROTECTIVE_STOP
        assert s.runtime_state == RuntimeState.PAUSED
        assert not s.robot_status_bits & RobotStatusBit.PROGRAM_RUNNING


def wait_for_data(receive, timeout: float = 3.0) -> bool:
    """True once a bare ``RTDEReceiveInterface`` has a first package (its timestamp moved off
    the 0 it reads before any data), False after ``timeout`` [s]."""
    t_end = time.monotonic() + timeout
    while receive.getTimestamp() <= 0.0:
        if time.monotonic() > t_end:
            return False
        time.sleep(0.005)
    return True


CLIENT = """
import sys, time
import numpy as np
from ur_surface.drivers.base import RobotState, ServoSettings
from ur_surface.drivers.rtde import RTDEDriver
d = RTDEDriver(sys.argv[1], ServoSettings(watchdog_min_frequency=20.0))
s = RobotState()
d.read_state(s)
target = s.tcp_pose_base.copy()
for i in range(100000):
    d.init_period()
    d.read_state(s)
    target[0] += 2e-5
    assert d.servo_l(target)
    d.kick_watchdog()
    if i == 250:
        print("streaming", flush=True)
    d.wait_period()
"""


def test_killed_client_makes_the_watchdog_stop_the_arm(fake_robot) -> None:
    import rtde_receive

    client = subprocess.Popen([sys.executable, "-c", CLIENT, fake_robot.host],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert client.stdout.readline().strip() == "streaming"
        os.kill(client.pid, signal.SIGKILL)  # no servoStop, no stopScript: only the watchdog
        client.wait(5)
    finally:
        if client.poll() is None:
            os.kill(client.pid, signal.SIGKILL)
    assert fake_robot.wait_for_log("RTDE watchdog: input_int_register_0 not updated")
    r = rtde_receive.RTDEReceiveInterface(fake_robot.host, 500.0, ["timestamp", "runtime_state",
                                          "robot_status_bits", "actual_TCP_speed"])
    try:
        # until the first package arrives the interface reads zeros (runtime_state 0 is
        # STOPPING): wait for data, then for the arm to come to rest
        assert wait_for_data(r)
        t_end = time.monotonic() + 3.0
        while time.monotonic() < t_end and (np.linalg.norm(r.getActualTCPSpeed()) > 0.0
                                            or r.getRuntimeState() != RuntimeState.STOPPED):
            time.sleep(0.01)
        assert r.getRuntimeState() == RuntimeState.STOPPED
        assert not r.getRobotStatus() & RobotStatusBit.PROGRAM_RUNNING
        assert np.linalg.norm(r.getActualTCPSpeed()) == 0.0  # the arm is at rest
    finally:
        r.disconnect()


#: A client that streams servoL until the link is lost, in its own process: after a lost or
#: stalled link ur_rtde keeps threads of its own (reconnect attempts, and on a stall the control
#: interface the driver abandons, see drivers/rtde.py) that must not outlive the test inside the
#: test process. argv: host, stale_timeout [s]. Prints "lost after T s: why", whether the loss
#: is latched, and "closed in T s, abandoned N".
LINK_CLIENT = """
import sys, time
from ur_surface.drivers.base import ConnectionLostError, RobotState, ServoSettings
from ur_surface.drivers.rtde import ABANDONED, RTDEDriver
d = RTDEDriver(sys.argv[1], ServoSettings(), stale_timeout=float(sys.argv[2]))
s = RobotState()
d.read_state(s)
target = s.tcp_pose_base.copy()
t_stream = t_lost = time.monotonic()
try:
    for _ in range(4000):  # 8 s unless the link goes
        d.init_period()
        d.read_state(s)
        d.servo_l(target)
        d.kick_watchdog()
        d.wait_period()
    print("not lost", flush=True)
except ConnectionLostError as exc:
    t_lost = time.monotonic()
    print(f"lost after {t_lost - t_stream:.3f} s: {exc}", flush=True)
try:
    d.servo_l(target)
    print("not latched", flush=True)
except ConnectionLostError:
    print("latched", flush=True)
d.close()
print(f"closed in {time.monotonic() - t_lost:.3f} s, abandoned {len(ABANDONED)}", flush=True)
"""


def run_link_client(host: str, stale_timeout: float = 0.1) -> tuple[str, float, bool, float, int]:
    """Run :data:`LINK_CLIENT`; (why it was lost, after [s], latched, close time [s],
    abandoned interfaces)."""
    client = subprocess.run([sys.executable, "-c", LINK_CLIENT, host, str(stale_timeout)],
                            capture_output=True, text=True, timeout=60)
    assert client.returncode == 0, client.stderr
    # (ur_rtde prints its own lines on stdout too)
    lines = [ln for ln in client.stdout.splitlines()
             if ln.startswith(("lost after", "not ", "latched", "closed in"))]
    assert len(lines) == 3 and lines[0].startswith("lost after"), client.stdout
    after, why = lines[0][len("lost after "):].split(" s: ", 1)
    closed_in, abandoned = lines[2][len("closed in "):].split(" s, abandoned ")
    return why, float(after), lines[1] == "latched", float(closed_in), int(abandoned)


@pytest.mark.fake_robot(faults=["connection_lost@2.5"])
def test_connection_lost_raises_and_the_watchdog_stops_the_arm(fake_robot) -> None:
    why, after, latched, closed_in, abandoned = run_link_client(fake_robot.host, 0.1)
    assert fake_robot.host in why
    assert after < 6.0  # the fault came at 2.5 s world time: seen at once
    assert latched  # no call reaches the client again
    # no servoStop / stopScript on a lost link (each would block ur_rtde for 300 s): just the
    # two disconnects (0.5 s each inside ur_rtde)
    assert closed_in < 3.0 and abandoned == 0
    assert fake_robot.wait_for_log("connection lost (injected)")
    # the robot-side watchdog (armed at connect) stopped the program and the arm
    assert fake_robot.wait_for_log("RTDE watchdog: input_int_register_0 not updated")
    assert fake_robot.wait_for_log("program stopped (RTDE watchdog)")


@pytest.mark.fake_robot(faults=["stream_stall@2.5"])
def test_a_stream_stalled_for_good_is_lost_and_closes_at_once(fake_robot) -> None:
    why, _, latched, closed_in, abandoned = run_link_client(fake_robot.host, 0.1)
    assert "stalled" in why and latched
    assert closed_in < 5.0  # servoStop / stopScript (300 s each on a stall) were not attempted
    assert abandoned == 1
    assert fake_robot.wait_for_log("program stopped (RTDE watchdog)")


@pytest.mark.fake_robot(faults=["stream_stall@2.5,duration=1.0"])
def test_stalled_stream_raises_connection_lost_error(fake_robot) -> None:
    # a stall that ends: the stream comes back while the driver has already given up on it
    why, _, latched, _, abandoned = run_link_client(fake_robot.host, 0.1)
    assert "stalled" in why and latched and abandoned == 1


@pytest.mark.fake_robot(faults=["nan@2.5,duration=0.5,signal=force"])
def test_nan_force_reaches_the_driver_as_nan(fake_robot) -> None:
    with RTDEDriver(fake_robot.host, SERVO) as d:
        s = RobotState()
        seen_nan = False
        t_end = time.monotonic() + 8.0
        while time.monotonic() < t_end and not seen_nan:
            d.init_period()
            d.read_state(s)
            d.kick_watchdog()
            seen_nan = bool(np.isnan(s.tcp_force_base).all())
            d.wait_period()
        assert seen_nan  # never turned into zero on the way
        assert np.isfinite(s.tcp_pose_base).all()


def test_two_robots_share_one_world(fake_robot) -> None:
    import rtde_receive

    with RTDEDriver(fake_robot.host, SERVO) as d:
        plate = rtde_receive.RTDEReceiveInterface(fake_robot.plate_host, 500.0,
                                                  ["timestamp", "actual_TCP_pose", "actual_q"])
        try:
            assert wait_for_data(plate)
            s = RobotState()
            d.read_state(s)
            t_plate = plate.getTimestamp()
            assert abs(s.timestamp - t_plate) < 0.1  # one world clock
            assert np.linalg.norm(np.subtract(plate.getActualQ(), s.q)) > 0.1  # two arms
        finally:
            plate.disconnect()


def test_dashboard_answers(fake_robot) -> None:
    with socket.create_connection((fake_robot.host, 29999), timeout=2.0) as sock:
        f = sock.makefile("rw", newline="\n")
        assert "Dashboard Server" in f.readline()
        answers = {}
        for q in ("PolyscopeVersion", "is in remote control", "robotmode", "programState",
                  "get serial number", "nonsense"):
            f.write(q + "\n")
            f.flush()
            answers[q] = f.readline().strip()
    assert answers["PolyscopeVersion"].startswith("URSoftware 5.")
    assert answers["is in remote control"] == "true"
    assert answers["robotmode"] == "Robotmode: RUNNING"
    assert answers["programState"].startswith("STOPPED")
    assert answers["get serial number"].isdigit()
    assert answers["nonsense"].startswith("could not understand")
