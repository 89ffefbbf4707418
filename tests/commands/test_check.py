"""``ur-surface check`` on the mock: the table and the exit status (the fake: tests/fake_controller/
test_check_teach.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ur_surface import cli

CONFIG = str(Path(__file__).resolve().parents[2] / "config" / "paper.yaml")


def check(capsys, *extra: str) -> tuple[int, str, str]:
    code = cli.main(["check", "--config", CONFIG, "--mock", "--window", "0.5", *extra])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_default_config_on_the_mock(capsys) -> None:
    code, out, err = check(capsys)
    assert code == 0, out
    lines = out.splitlines()
    assert len(lines) == 15 and all(line.startswith("PASS  ") for line in lines), out
    for item in ("reach", "workspace", "F/T at rest", "speed slider", "TCP", "sim surface",
                 "payload"):
        assert any(item in line and line.startswith("PASS") for line in lines), (item, out)
    assert "0 failed, 0 warnings" in err
    # payload_mass null: the robot's installation payload is the one in use, and says so
    assert any("1.00 kg" in x and "robot's installation" in x for x in lines), out


@pytest.mark.parametrize(("overrides", "item", "words"), [
    (["task.start_pose_base=[0.9, 0.0, 0.215, 3.14159265, 0, 0]",
      "limits.workspace_max=[2, 2, 2]"], "reach", "out of reach"),
    (["limits.workspace_max=[0.4, 1.0, 1.2]"], "workspace", "outside the workspace box"),
    (["sim.surface.kind=sphere"], "sim surface", "inside the simulated sphere"),
    # the mock's installation payload is 1.0 kg at 5 cm: a config that says otherwise
    (["robot.payload_mass=1.5", "robot.payload_cog_flange=[0, 0, 0.05]"], "payload",
     "the config's 1.50 kg"),
    (["sim.faults=[{kind: speed_slider, t: 0, magnitude: 0.5}]"], "speed slider", "at 50 %"),
    (["sim.faults=[{kind: freeze, signal: force, t: 0}]"], "F/T at rest", "(frozen)"),
])
def test_fails_give_the_line_and_exit_1(capsys, overrides, item, words) -> None:
    sets = [a for o in overrides for a in ("--set", o)]
    code, out, _ = check(capsys, *sets)
    assert code == 1, out
    fails = [line for line in out.splitlines() if line.startswith("FAIL")]
    assert any(item in line and words in line for line in fails), out


@pytest.mark.parametrize("model", ["ur10e", "ur16e"])
def test_the_mock_is_the_configured_model(capsys, model) -> None:
    code, out, _ = check(capsys, "--set", f"robot.model={model}")
    assert code == 0, out
    lines = out.splitlines()
    name = model.upper().removesuffix("E")
    assert any(x.startswith("PASS  robot model") and f"{name} ({model})" in x for x in lines), out
    # the mock's joints and TCP pose agree through the model's DH table
    assert any(x.startswith("PASS  TCP") for x in lines), out


def test_a_start_pose_the_ur5e_reaches_fails_on_the_ur3e(capsys) -> None:
    assert check(capsys)[0] == 0
    code, out, _ = check(capsys, "--set", "robot.model=ur3e")
    assert code == 1
    fails = [line for line in out.splitlines() if line.startswith("FAIL")]
    assert len(fails) == 1 and "reach" in fails[0] and "UR3E" in fails[0], out


def test_path_through_a_singularity(capsys, tmp_path) -> None:
    t = np.linspace(0.0, 20.0, 41)
    rows = np.column_stack([t, -0.40 * t / 20.0, np.zeros((41, 5))])
    f = tmp_path / "sing.csv"
    np.savetxt(f, rows, delimiter=",")
    code, out, _ = check(capsys, "--set", "task.path.kind=csv", "--set", f"task.path.csv.file={f}")
    assert code == 1
    assert any(line.startswith("FAIL") and "singularity" in line for line in out.splitlines())


def test_bad_config_is_exit_2(capsys, tmp_path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_bytes(b"robot: {gain: 10}\n")
    assert cli.main(["check", "--config", str(bad), "--mock"]) == 2
    assert "robot.gain" in capsys.readouterr().err


def test_no_robot_is_exit_3(capsys) -> None:
    code = cli.main(["check", "--config", CONFIG, "--robot-ip", "127.0.0.9"])
    err = capsys.readouterr().err
    assert code == 3
    assert "127.0.0.9" in err and "RTDE port 30004" in err and "refused" in err
