"""``ur-surface check`` and ``teach`` through the real ur_rtde client against the fake."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from ur_surface.log import load_log
from ur_surface.loop import Phase
from ur_surface.paths import read_pose_csv

REPO = Path(__file__).resolve().parents[2]
CONFIG = "config/paper.yaml"


def cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ur_surface.cli", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


def check(host: str, *extra: str) -> subprocess.CompletedProcess:
    return cli("check", "--config", CONFIG, "--robot-ip", host, "--window", "1", *extra)


def fails(p: subprocess.CompletedProcess) -> list[str]:
    return [line for line in p.stdout.splitlines() if line.startswith("FAIL")]


def dashboard(host: str, line: str) -> str:
    with socket.create_connection((host, 29999), timeout=5.0) as s:
        f = s.makefile("rw")
        f.readline()
        f.write(line + "\n")
        f.flush()
        return f.readline().strip()


def test_check_passes_on_the_default_config(fake_robot) -> None:
    p = check(fake_robot.host)
    assert p.returncode == 0, p.stdout + p.stderr
    lines = p.stdout.splitlines()
    assert len(lines) == 14 and all(x.startswith("PASS  ") for x in lines), p.stdout
    assert "0 failed, 0 warnings" in p.stderr
    items = [line.split()[1] for line in lines]
    assert {"reach", "workspace", "controller", "TCP", "speed", "F/T", "payload"} <= set(items)
    # payload_mass null (config/paper.yaml): the robot's installation payload is in use
    assert any("payload" in x and "1.00 kg" in x and "installation" in x for x in lines)
    assert "RTDEControlInterface" not in p.stderr
    assert "control script playing" not in fake_robot.log()  # read-only: nothing uploaded


@pytest.mark.fake_robot(args=["--speed-slider", "0.5"])
def test_check_speed_slider_at_50_percent(fake_robot) -> None:
    p = check(fake_robot.host)
    assert p.returncode == 1
    assert any("speed slider" in line and "50 %" in line for line in fails(p)), p.stdout


@pytest.mark.fake_robot(args=["--ft-frozen"])
def test_check_frozen_force_torque_sensor(fake_robot) -> None:
    p = check(fake_robot.host)
    assert p.returncode == 1
    assert any("F/T at rest" in line and "frozen" in line for line in fails(p)), p.stdout


def test_check_payload_mismatch(fake_robot) -> None:
    # the robot's installation payload is 1.0 kg at 5 cm (the fake's); the config says 1.5 kg
    p = check(fake_robot.host, "--set", "robot.payload_mass=1.5",
              "--set", "robot.payload_cog_flange=[0, 0, 0.05]")
    assert p.returncode == 1
    line = next(x for x in fails(p) if "payload" in x)
    assert "1.00 kg" in line and "1.50 kg" in line and "robot.payload_mass" in line
    ok = check(fake_robot.host, "--set", "robot.payload_mass=1.0",
               "--set", "robot.payload_cog_flange=[0, 0, 0.05]")
    assert ok.returncode == 0, ok.stdout
    assert any(x.startswith("PASS  payload") for x in ok.stdout.splitlines())


def test_check_unreachable_start_pose_singular_path_and_out_of_the_box(fake_robot,
                                                                      tmp_path) -> None:
    host = fake_robot.host
    p = check(host, "--set", "task.start_pose_base=[0.9, 0, 0.215, 3.14159265, 0, 0]",
              "--set", "limits.workspace_max=[2, 2, 2]")
    assert p.returncode == 1
    assert [x.split()[1] for x in fails(p)] == ["reach"], p.stdout
    assert "task.start_pose_base" in fails(p)[0] and "out of reach" in fails(p)[0]
    # a path that runs to the base axis (the shoulder singularity)
    t = np.linspace(0.0, 20.0, 41)
    rows = np.column_stack([t, -0.40 * t / 20.0, np.zeros((41, 5))])
    csv = tmp_path / "sing.csv"
    np.savetxt(csv, rows, delimiter=",")
    p = check(host, "--set", "task.path.kind=csv", "--set", f"task.path.csv.file={csv}")
    assert p.returncode == 1
    assert any(x.split()[1] == "reach" and "singularity" in x for x in fails(p)), p.stdout
    # a box the path leaves
    p = check(host, "--set", "limits.workspace_max=[0.4, 1.0, 1.2]")
    assert p.returncode == 1
    assert any("workspace" in x and "outside the workspace box" in x for x in fails(p))


@pytest.mark.fake_robot(args=["--set", "robot.model=ur10e"])
def test_the_fake_is_the_configured_model(fake_robot) -> None:
    # a UR10e fake: its joints, TCP pose and dashboard agree with a ur10e config ...
    p = check(fake_robot.host, "--set", "robot.model=ur10e")
    assert p.returncode == 0, p.stdout + p.stderr
    lines = p.stdout.splitlines()
    assert any(x.startswith("PASS  robot model") and "UR10 (ur10e)" in x for x in lines)
    assert any(x.startswith("PASS  TCP") for x in lines), p.stdout
    # ... and a ur5e config is told which arm it is talking to
    p = check(fake_robot.host)
    assert p.returncode == 1
    assert any("robot model" in x and "UR10" in x and "robot.model" in x for x in fails(p))
    # moveJ through the real client: the joints end at the target and the controller's TCP
    # pose is the UR10e's forward kinematics of them (not the UR5e's)
    import rtde_control
    import rtde_receive

    from ur_surface.kinematics import URKinematics

    rc = rtde_control.RTDEControlInterface(fake_robot.host)
    rr = rtde_receive.RTDEReceiveInterface(fake_robot.host)
    try:
        q1 = np.array(rr.getActualQ()) + np.array([0.2, -0.1, 0.15, 0.0, 0.1, 0.3])
        assert rc.moveJ(q1.tolist(), 1.0, 2.0)
        time.sleep(0.5)  # the servo settles on the last target
        q = np.array(rr.getActualQ())
        np.testing.assert_allclose(q, q1, atol=1e-3)
        tcp = np.array(rr.getActualTCPPose())
        for model, near in (("ur10e", True), ("ur5e", False)):
            kin = URKinematics(model)
            kin.set_tcp(np.array([0, 0, 0.1, 0, 0, 0]))  # the fake's installation TCP
            gap = np.linalg.norm(kin.tcp_pose(q)[:3] - tcp[:3])
            assert bool(gap < 1e-6) is near, (model, gap)
    finally:
        rc.stopScript()
        rc.disconnect()
        rr.disconnect()


def test_teach_prints_a_start_pose_that_run_reaches_within_1_mm(fake_robot, tmp_path) -> None:
    host = fake_robot.host
    p = cli("teach", "--config", CONFIG, "--robot-ip", host)
    assert p.returncode == 0, p.stderr
    line = p.stdout.strip().splitlines()[-1]
    assert line.startswith("task.start_pose_base: [") and "robot.tcp_offset_flange" in line
    start = np.array(yaml.safe_load(line)["task.start_pose_base"])

    # record while the arm is moved "by hand" (the fake's teach-mode hook): it ends 22 mm away
    csv = tmp_path / "taught.csv"
    rec = subprocess.Popen([sys.executable, "-m", "ur_surface.cli", "teach", "--config", CONFIG,
                            "--robot-ip", host, "--record", str(csv)], cwd=REPO,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = np.array(yaml.safe_load(rec.stdout.readline())["task.start_pose_base"])
    np.testing.assert_allclose(first, start, atol=1e-5)
    target = first.copy()
    target[:2] += (0.02, -0.01)  # 2 cm along base x, 1 cm along -y, same orientation
    reply = dashboard(host, "fake hand_move " + " ".join(f"{v:.6f}" for v in target))
    assert "moving by hand" in reply, reply
    time.sleep(1.5)  # 22 mm at 0.05 m/s
    rec.send_signal(signal.SIGINT)
    _, err = rec.communicate(timeout=30)
    assert rec.returncode == 0, err
    rows = read_pose_csv(csv)
    assert rows.shape[0] > 20
    np.testing.assert_allclose(rows[0, 1:], 0.0, atol=1e-6)
    # tool pointing down: start tool x = base x, y = -base y
    np.testing.assert_allclose(rows[-1, 1:4], [0.02, 0.01, 0.0], atol=5e-4)

    # run goes back to the pose teach printed
    r = cli("run", "--config", CONFIG, "--robot-ip", host, "--quiet", "--log-dir",
            str(tmp_path), "--set", "log.name=taught", "--duration", "0.5",
            "--set", "task.start_pose_base=[" + ", ".join(map(str, start)) + "]",
            "--set", "limits.max_consecutive_overruns=50",
            "--set", "task.approach_max_distance=0.1", timeout=180)  # taught 50 mm above
    assert r.returncode == 0, r.stderr + fake_robot.log()[-2000:]
    log = load_log(tmp_path / "taught.npz")
    approach = log.ticks["phase"] == int(Phase.APPROACH)
    reached = log.vector("tcp_pose_base")[approach][0]
    assert np.linalg.norm(reached[:3] - start[:3]) < 1e-3
