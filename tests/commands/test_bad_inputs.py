"""Bad command-line inputs found on a first session (issue 12): one line, exit 2, nothing
connected or started. Each failed before (traceback, or silently accepted)."""

from __future__ import annotations

from pathlib import Path

import pytest

from ur_surface import cli
from ur_surface.commands import run as run_command

REPO = Path(__file__).resolve().parents[2]
CONFIG = str(REPO / "config" / "paper.yaml")


@pytest.fixture
def no_connect(monkeypatch):
    def refuse(config, mock):
        raise AssertionError("a driver was created for a bad invocation")

    monkeypatch.setattr(run_command, "make_driver", refuse)


def one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


@pytest.mark.parametrize(("args", "words"), [
    (["--duration", "inf"], "--duration: expected a positive number of seconds (finite)"),
    (["--duration", "nan"], "--duration: expected a positive number of seconds (finite)"),
    (["--jobs", "0"], "--jobs: expected at least 1, got 0"),
    (["--jobs", "-3"], "--jobs: expected at least 1, got -3"),
    (["--estimators", ""], "--estimators: expected a comma-separated list"),
    (["--out", "FILE"], "exists and is not a directory"),
    (["--out", "FILE/sub"], "cannot create it"),
])
def test_sim_refuses(capsys, tmp_path, args, words) -> None:
    f = tmp_path / "a_file"
    f.write_text("x")
    args = [a.replace("FILE", str(f)) for a in args]
    assert cli.main(["sim", "--config", CONFIG, "--no-progress", *args]) == 2
    assert words in one_line(capsys)


def test_sim_reads_the_csv_path_before_any_job(capsys, tmp_path) -> None:
    csv = tmp_path / "nan.csv"
    csv.write_text("t,x,y,z,rx,ry,rz\n0,0,0,0,0,0,0\n1,nan,0,0,0,0,0\n")
    code = cli.main(["sim", "--config", CONFIG, "--no-progress", "--out", str(tmp_path / "o"),
                     "--set", "task.path.kind=csv", "--set", f"task.path.csv.file={csv}"])
    assert code == 2
    assert "NaN" in one_line(capsys)


@pytest.mark.parametrize("where", ["FILE", "FILE/sub", "/proc/ur_surface_logs"])
def test_run_log_dir_unusable(capsys, tmp_path, no_connect, where) -> None:
    f = tmp_path / "a_file"
    f.write_text("x")
    code = cli.main(["run", "--config", CONFIG, "--mock", "--log-dir",
                     where.replace("FILE", str(f))])
    assert code == 2
    line = one_line(capsys)
    assert line.startswith("ur-surface run: --log-dir / log.directory ")


def test_plate_log_dir_is_a_file(capsys, tmp_path) -> None:
    f = tmp_path / "a_file"
    f.write_text("x")
    assert cli.main(["plate", "--config", CONFIG, "--mock", "--log-dir", str(f)]) == 2
    assert "is a file, not a directory" in one_line(capsys)


def test_report_out_is_a_file(capsys, tmp_path) -> None:
    f = tmp_path / "a_file"
    f.write_text("x")
    assert cli.main(["report", str(tmp_path / "none.npz"), "--out", str(f)]) == 2
    assert "--out" in one_line(capsys)


def test_duration_error_names_the_option_typed(capsys, no_connect) -> None:
    assert cli.main(["run", "--config", CONFIG, "--mock", "--duration", "-1"]) == 2
    line = one_line(capsys)
    assert "--duration" in line and "--set" not in line and "follow_duration" not in line


def test_run_uses_robot_ip_from_the_config(capfd, tmp_path) -> None:
    code = cli.main(["run", "--config", CONFIG, "--set", "robot.ip=127.0.0.9", "--log-dir",
                     str(tmp_path)])
    err = capfd.readouterr().err  # file descriptor 2: ur_rtde's own lines would be here
    assert code == 3
    assert "connecting to the robot at 127.0.0.9" in err
    assert "could not connect to the robot at 127.0.0.9 (tried RTDE 30004" in err
    assert "connect: Connection refused" not in err  # ur_rtde's own line does not reach us


@pytest.mark.parametrize(("data", "words"), [
    (bytes(range(256)) * 2, "not a text file (byte 128 is not UTF-8)"),
    ("robot:\n  gain: 300\n".encode("utf-16"), "the file is UTF-16 text: save it as UTF-8"),
    ("robot:\n  gain: 300\n".encode("utf-16-le"), "contains NUL bytes"),
    (("a: " + "[" * 3000 + "]" * 3000 + "\n").encode(), "nested too deeply"),
    (b"robot:\n  gain: [1,\n  x: {\n", "not valid YAML at line 4, column 1"),
    (b"controller:\n  position:\n    d_free: 1.0e+300\n", "controller.position.d_free"),
])
def test_bad_config_files(capsys, tmp_path, no_connect, data, words) -> None:
    f = tmp_path / "bad.yaml"
    f.write_bytes(data)
    assert cli.main(["run", "--config", str(f), "--mock"]) == 2
    line = one_line(capsys)
    assert words in line and str(f) in line


@pytest.mark.parametrize(("args", "words"), [
    (["--tool-cog", "a,b,c"], "--tool-cog expects X,Y,Z in metres, got 'a,b,c'"),
    (["--tool-cog", "0,0"], "--tool-cog expects X,Y,Z in metres"),
    (["--wire-log", "DIR/missing/wire.log"], "--wire-log: cannot open"),
])
def test_fake_robot_refuses(capsys, tmp_path, monkeypatch, args, words) -> None:
    from ur_surface_sim.fake_controller import app

    def refuse(*a, **k):
        raise AssertionError("the fake was started for a bad invocation")

    monkeypatch.setattr(app, "run_fake", refuse)
    args = [a.replace("DIR", str(tmp_path)) for a in args]
    assert cli.main(["fake-robot", "--config", CONFIG, *args]) == 2
    assert words in one_line(capsys)


def test_fake_robot_closes_its_wire_log(tmp_path, monkeypatch) -> None:
    from ur_surface_sim.fake_controller import app

    seen = {}

    def fake(*a, wire_log, **k):
        wire_log("hello")
        seen["wire_log"] = wire_log

    monkeypatch.setattr(app, "run_fake", fake)
    path = tmp_path / "wire.log"
    assert cli.main(["fake-robot", "--config", CONFIG, "--wire-log", str(path)]) == 0
    assert path.read_text() == "hello\n"
    with pytest.raises(ValueError, match="closed file"):
        seen["wire_log"]("after the run")
