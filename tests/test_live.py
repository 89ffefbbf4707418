"""The live view: a Foxglove WebSocket client receives a run's channels at about 50 Hz.

Servers bind to 127.0.0.1 on a free port (``--live 127.0.0.1:0``); every wait is bounded.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from tests.foxglove_client import record
from ur_surface.live import LiveError, LiveView, open_live, parse_address
from ur_surface.log import TICK_COLUMNS, LogWriter

REPO = Path(__file__).resolve().parents[1]
#: topics published on every row (the mock knows the true normal throughout)
EVERY_ROW = ("/wrench/force", "/wrench/torque", "/tcp_pose", "/command_pose", "/normal/true",
             "/tf", "/scene", "/state")
#: topics with data from the follow phase on (the path, the estimate once contact is made)
FROM_CONTACT = ("/desired_pose", "/desired_path", "/normal/estimated")


def _wait_for_url(proc: subprocess.Popen, timeout: float) -> str:
    end = time.monotonic() + timeout
    lines = []
    while time.monotonic() < end:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if m := re.search(r"live view at (ws://127\.0\.0\.1:\d+)", line):
            return m.group(1)
    proc.kill()
    raise AssertionError(f"no live view address printed: {lines}")


def test_a_client_receives_the_channels_of_run_mock_at_50_hz(tmp_path):
    cmd = [sys.executable, "-m", "ur_surface.cli", "run", "--mock", "--paced", "--quiet",
           "--duration", "2", "--log-dir", str(tmp_path), "--live", "127.0.0.1:0"]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        url = _wait_for_url(proc, timeout=60)
        got = record(url, seconds=60, until_closed=True)
        proc.wait(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 0, proc.stderr.read()
    for topic in (*EVERY_ROW, *FROM_CONTACT, "/phase", "/faults"):
        assert topic in got.channels, topic
    rates = {t: got.rate(t) for t in (*EVERY_ROW, *FROM_CONTACT)}
    assert all(40.0 <= r <= 55.0 for r in rates.values()), rates
    assert got.channels["/tcp_pose"]["schemaName"] == "foxglove.PoseInFrame"
    assert got.channels["/desired_path"]["schemaName"] == "foxglove.PosesInFrame"
    # at least 2 s of following at 50 Hz reached the client, with the run's phases
    state = got.json("/state")
    names = [s["phase_name"] for s in state]
    assert names.count("follow") >= 90
    assert {"approach", "follow", "retract"} <= set(names)
    t = np.array([s["t"] for s in state])
    assert np.all(np.diff(t) > 0)  # each row once, in order
    assert 0.015 < np.median(np.diff(t)) < 0.025  # every 10th servo tick, about
    assert any(b"phase: follow" in p for p in got.payloads["/phase"])


def test_sim_one_run_live_and_several_runs_refused(tmp_path):
    base = [sys.executable, "-m", "ur_surface.cli", "sim", "--no-progress", "--duration", "3",
            "--out", str(tmp_path / "out"), "--live", "127.0.0.1:0"]
    done = subprocess.run([*base, "--scenario", "all"], cwd=REPO, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2 and "--live shows one run" in done.stderr
    proc = subprocess.Popen([*base, "--scenario", "fast", "--estimators", "rgd"], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = _wait_for_url(proc, timeout=60)
        got = record(url, seconds=120, until_closed=True)
        proc.wait(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, proc.stderr.read()
    for topic in (*EVERY_ROW, *FROM_CONTACT):
        assert 40.0 <= got.rate(topic) <= 55.0, (topic, got.rate(topic))
    state = got.json("/state")
    follow = [s for s in state if s["phase_name"] == "follow"]
    assert follow and all(s["angle_error_deg"] is not None for s in follow)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_taken_port_is_refused_before_connecting(tmp_path):
    with LiveView("127.0.0.1", 0) as taken:
        cmd = [sys.executable, "-m", "ur_surface.cli", "run", "--mock", "--duration", "1",
               "--log-dir", str(tmp_path), "--live", f"127.0.0.1:{taken.port}"]
        done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "cannot serve on 127.0.0.1" in done.stderr
    assert "connecting" not in done.stderr and not list(tmp_path.iterdir())


def test_addresses():
    assert parse_address("127.0.0.1:0") == ("127.0.0.1", 0)
    assert parse_address("9000") == ("127.0.0.1", 9000)
    assert parse_address("[::1]:9000") == ("::1", 9000)
    for bad in ("x:y", "127.0.0.1:70000", ""):
        with pytest.raises(LiveError, match="--live"):
            parse_address(bad)
    assert open_live(None, "run") is None


def test_missing_extra_is_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "foxglove", None)
    with pytest.raises(LiveError, match=r"needs foxglove .*pip install 'ur-surface\[live\]'"):
        LiveView("127.0.0.1", 0)


def test_a_row_is_published_once_and_the_view_stops_when_the_loop_does(tmp_path):
    writer = LogWriter(tmp_path / "rows", TICK_COLUMNS).start()
    view = LiveView("127.0.0.1", _free_port(), rate=50.0)
    try:
        view.attach(writer)
        writer.row[:] = np.nan
        writer.row[writer.index("phase")] = 5
        writer.row[writer.index("host_time")] = time.time()
        writer.view("tcp_pose_base")[:] = (0.4, 0.0, 0.2, 3.14, 0.0, 0.0)
        writer.commit()
        deadline = time.monotonic() + 5
        while view.published == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.3)  # 15 more periods without a new row
        assert view.published == 1 and view.error is None
    finally:
        view.close()
        writer.close()
    view.close()  # idempotent


def _watch(view: LiveView, seconds: float) -> tuple[threading.Thread, list]:
    """A client subscribed to every channel of ``view`` (in a thread) for ``seconds``."""
    got: list = []
    thread = threading.Thread(target=lambda: got.append(record(view.url, seconds)), daemon=True)
    thread.start()
    deadline = time.monotonic() + 10
    while not view.watched and time.monotonic() < deadline:
        time.sleep(0.01)
    return thread, got


def test_rows_of_zeros_and_nan_are_shown_without_an_error(tmp_path):
    writer = LogWriter(tmp_path / "odd", TICK_COLUMNS).start()
    view = LiveView("127.0.0.1", 0, rate=100.0)
    try:
        view.attach(writer)
        watcher, got = _watch(view, 2.0)  # a client subscribed: the messages are built
        for fill in (0.0, np.nan, 0.0):
            writer.row[:] = fill
            writer.commit()
            deadline = time.monotonic() + 5
            rows = writer.rows
            while view.published + view.failed < rows and time.monotonic() < deadline:
                time.sleep(0.01)
        assert (view.published, view.failed, view.error) == (3, 0, None)
        watcher.join(timeout=10)
        assert got and len(got[0].times.get("/state", [])) >= 1
    finally:
        view.close()
        writer.close()


def test_the_view_knows_whether_anybody_watches(tmp_path):
    writer = LogWriter(tmp_path / "watch", TICK_COLUMNS).start()
    view = LiveView("127.0.0.1", 0, rate=100.0)
    try:
        view.attach(writer)
        assert not view.watched  # nobody: the thread encodes nothing
        watcher, _ = _watch(view, 0.5)
        assert view.watched
        watcher.join(timeout=10)  # the client disconnects
        deadline = time.monotonic() + 5
        while view.watched and time.monotonic() < deadline:
            time.sleep(0.01)
        assert not view.watched
    finally:
        view.close()
        writer.close()


def _commit_row(writer: LogWriter) -> None:
    writer.row[:] = np.nan
    writer.row[writer.index("phase")] = 5
    writer.row[writer.index("host_time")] = time.time()
    writer.view("tcp_pose_base")[:] = (0.4, 0.0, 0.2, 3.14, 0.0, 0.0)
    writer.commit()


def _wait(condition, seconds: float = 10.0) -> bool:
    deadline = time.monotonic() + seconds
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.01)
    return condition()


def test_the_server_process_ignores_ctrl_c_and_publishes_on(tmp_path):
    writer = LogWriter(tmp_path / "sigint", TICK_COLUMNS).start()
    view = LiveView("127.0.0.1", 0, rate=100.0)
    try:
        view.attach(writer)
        _commit_row(writer)
        assert _wait(lambda: view.published == 1)
        os.kill(view._process.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group
        time.sleep(0.2)
        _commit_row(writer)
        assert _wait(lambda: view.published == 2) and view._process.is_alive()
    finally:
        view.close()
        writer.close()
    assert view.error is None and not view._process.is_alive()


def test_a_dead_server_process_stops_the_view_not_the_run(tmp_path, capsys):
    writer = LogWriter(tmp_path / "killed", TICK_COLUMNS).start()
    view = LiveView("127.0.0.1", 0, rate=100.0)
    try:
        view.attach(writer)
        _commit_row(writer)
        assert _wait(lambda: view.published == 1)
        view._process.kill()
        view._process.join(10)
        for _ in range(20):  # the loop goes on committing; the feeder's writes fail
            _commit_row(writer)
            time.sleep(0.02)
        assert _wait(lambda: view.error is not None)
        assert writer.rows == 21
    finally:
        t0 = time.monotonic()
        view.close()  # does not hang on the dead process
        writer.close()
    assert time.monotonic() - t0 < 5.0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "live view" in err and "the live server stopped" in err


def test_a_view_closed_before_it_is_attached_ends_its_server_at_once():
    view = LiveView("127.0.0.1", 0)  # e.g. the command stops on a bad --out before running
    t0 = time.monotonic()
    view.close()
    assert time.monotonic() - t0 < 5.0
    assert not view._process.is_alive() and view._process.exitcode == 0 and view.error is None
