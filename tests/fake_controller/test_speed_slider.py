"""The speed slider on the fake: it slows the arm, the controller reports it, ``run`` stops on it
(SPEED_SCALED, or warns with robot.speed_scaling_action: warn) and ``check`` fails on it, all
through the real ur_rtde client."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ur_surface.log import load_log
from ur_surface.phases import Phase

REPO = Path(__file__).resolve().parents[2]
CONFIG = "config/paper.yaml"


def cli(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ur_surface.cli", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


def run(host: str, log_dir: Path, name: str, *extra: str) -> subprocess.CompletedProcess:
    return cli("run", "--config", CONFIG, "--robot-ip", host, "--quiet", "--log-dir",
               str(log_dir), "--set", f"log.name={name}", "--duration", "0.5",
               # the fake shares 2 cores with its client: allow late periods in a row
               "--set", "limits.max_consecutive_overruns=50", *extra)


@pytest.mark.slow
@pytest.mark.fake_robot(args=["--speed-slider", "0.5"])
def test_run_and_check_against_a_fake_at_50_percent(fake_robot, tmp_path) -> None:
    host = fake_robot.host
    r = run(host, tmp_path, "scaled")
    assert r.returncode == 1, r.stderr + fake_robot.log()[-2000:]
    assert "SPEED_SCALED" in r.stderr and "speed_scaling 0.50" in r.stderr, r.stderr
    log = load_log(tmp_path / "scaled.npz")
    follow = log.ticks["phase"] == int(Phase.FOLLOW)
    assert follow.any()  # it reached the path: the fault is the slider, in FOLLOW
    assert np.all(log.ticks["speed_scaling"] == 0.5)

    w = run(host, tmp_path, "warned", "--set", "robot.speed_scaling_action=warn")
    assert w.returncode == 0, w.stderr + fake_robot.log()[-2000:]
    assert "warning: speed_scaling below 1" in w.stdout + w.stderr

    c = cli("check", "--config", CONFIG, "--robot-ip", host, "--window", "1")
    assert c.returncode == 1
    fails = [x for x in c.stdout.splitlines() if x.startswith("FAIL")]
    assert len(fails) == 1 and "speed slider" in fails[0] and "50 %" in fails[0], c.stdout


def move_seconds(host: str) -> float:
    """Controller time [s] of a 10 cm moveL at 0.1 m/s through the real client (the
    controller's timestamps: not the wall clock of a loaded machine)."""
    import rtde_control
    import rtde_receive

    rc = rtde_control.RTDEControlInterface(host)
    rr = rtde_receive.RTDEReceiveInterface(host)
    try:
        pose = list(rr.getActualTCPPose())
        there = list(pose)
        there[0] += 0.1
        t0 = rr.getTimestamp()
        assert rc.moveL(there, 0.1, 1.0)
        took = rr.getTimestamp() - t0
        assert abs(rr.getActualTCPPose()[0] - there[0]) < 1e-3
        assert rc.moveL(pose, 0.5, 1.0)
        return took
    finally:
        rc.stopScript()
        rc.disconnect()
        rr.disconnect()


def test_the_slider_slows_a_move_and_is_set_over_rtde(fake_robot) -> None:
    import rtde_io
    import rtde_receive

    host = fake_robot.host
    full = move_seconds(host)  # 1.1 s
    io = rtde_io.RTDEIOInterface(host)
    try:
        assert io.setSpeedSlider(0.5)  # what a script would do; the fake's slider follows it
    finally:
        io.disconnect()
    rr = rtde_receive.RTDEReceiveInterface(host)
    t_end = time.monotonic() + 10.0
    while rr.getSpeedScaling() != 0.5 and time.monotonic() < t_end:
        time.sleep(0.01)
    assert rr.getSpeedScaling() == 0.5 and rr.getTargetSpeedFraction() == 0.5
    rr.disconnect()
    half = move_seconds(host)  # 2.2 s
    # twice as long (the client sees the end of the move a few packages late: 10 % margin)
    assert 1.8 < half / full < 2.2, (full, half)
