"""Read a :class:`~ur_surface.preflight.robot_checks.RobotSnapshot` from a UR controller.

Read-only; the mock's is :func:`ur_surface_sim.preflight.probe_mock`.

On a robot only reading interfaces are used: ``RTDEReceiveInterface`` (no control script is
uploaded, a running program is left alone) and a few dashboard questions (``PolyscopeVersion``,
``is in remote control``, ``get robot model``). ur_rtde's console output is caught
(:mod:`ur_surface.drivers.rtde_messages`).
"""

from __future__ import annotations

import time

import numpy as np

from ur_surface.drivers.base import ConnectionLostError
from ur_surface.drivers.rtde_messages import (
    Captured,
    captured_fd2,
    connect_failure,
    dashboard_query,
    probe_ports,
)
from ur_surface.preflight.robot_checks import RobotSnapshot

#: what the check subscribes to (ft_raw_wrench left out: not needed, not on PolyScope < 5.9)
VARIABLES = ("timestamp", "robot_mode", "safety_mode", "runtime_state", "actual_q",
             "actual_TCP_pose", "actual_TCP_force", "speed_scaling", "target_speed_fraction",
             "payload", "payload_cog")
#: addresses for which ur_rtde skips the remote-control check (see the protocol notes)
LOCAL_HOSTS = ("localhost", "127.0.0.1", "192.168.56.101")


def read_window(read, timestamp, seconds: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Call ``read()`` (-> (6,)) once per new ``timestamp()`` for ``seconds``; (times, values)."""
    times, values = [], []
    last = -1.0
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        ts = timestamp()
        if ts != last:
            last = ts
            times.append(ts)
            values.append(read())
        time.sleep(0.25 * period)
    return np.asarray(times), np.asarray(values, dtype=float).reshape(-1, 6)


def probe_robot(host: str, frequency: float, window: float = 2.0) -> RobotSnapshot:
    """Snapshot of the robot at ``host`` (ConnectionLostError with one line when unreachable)."""
    failed = probe_ports(host)
    if failed:
        raise ConnectionLostError(connect_failure(host, ConnectionError(failed[0]), Captured()))
    import rtde_receive

    with captured_fd2() as captured:
        try:
            r = rtde_receive.RTDEReceiveInterface(host, frequency, list(VARIABLES))
            error = None
        except RuntimeError as exc:
            error = exc
    if error is not None:
        raise ConnectionLostError(connect_failure(host, error, captured))
    try:
        t_end = time.monotonic() + 2.0
        while r.getTimestamp() <= 0.0 and time.monotonic() < t_end:
            time.sleep(0.001)
        if r.getTimestamp() <= 0.0:
            raise ConnectionLostError(f"connected to the robot at {host} but no RTDE data came")
        s = RobotSnapshot(
            robot_mode=int(r.getRobotMode()), safety_mode=int(r.getSafetyMode()),
            runtime_state=int(r.getRuntimeState()), q=np.array(r.getActualQ()),
            tcp_pose_base=np.array(r.getActualTCPPose()), payload_mass=float(r.getPayload()),
            payload_cog_flange=np.array(r.getPayloadCog()),
            speed_scaling=float(r.getSpeedScaling()),
            target_speed_fraction=float(r.getTargetSpeedFraction()),
        )
        s.times, s.forces = read_window(r.getActualTCPForce, r.getTimestamp, window,
                                        1.0 / frequency)
    except RuntimeError as exc:
        raise ConnectionLostError(f"lost the RTDE connection to {host}: {exc}") from exc
    finally:
        with captured_fd2():
            r.disconnect()
            del r
    questions = ["PolyscopeVersion", "get robot model"]
    if host not in LOCAL_HOSTS:
        questions.append("is in remote control")
    replies = dashboard_query(host, questions)
    s.version = replies[0] if replies else ""
    s.model = replies[1] if len(replies) > 1 else ""
    if len(replies) > 2:
        s.remote_control = replies[2].strip().lower() == "true"
    return s
