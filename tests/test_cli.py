"""ur_surface.cli: a closed standard output is a quiet exit; other broken pipes are not hidden."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from ur_surface import cli


def test_closed_stdout_is_a_quiet_exit() -> None:
    # stdout is a pipe whose read end is closed before the command writes: every write fails
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "ur_surface.cli", "config", "schema"],
            stdout=write_end, stderr=subprocess.PIPE, text=True, timeout=120, check=False,
        )
    finally:
        os.close(write_end)
    assert proc.stderr == ""
    assert proc.returncode == cli.EXIT_STDOUT_CLOSED == 141


def test_open_stdout_exits_normally() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "ur_surface.cli", "config", "schema"],
        capture_output=True, text=True, timeout=120, check=False,
    )
    assert proc.returncode == 0 and proc.stdout.startswith("{") and proc.stderr == ""


def test_a_broken_pipe_elsewhere_is_raised(monkeypatch, capfd) -> None:
    # e.g. a socket: stdout (here a file) is fine, so the error is not swallowed
    def dispatch(argv):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(cli, "_dispatch", dispatch)
    with pytest.raises(BrokenPipeError):
        cli.main([])
