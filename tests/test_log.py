"""ur_surface.log: background writer -> .npz; the .npy journal is valid while running and after
a crash (writer never closed, process killed), and load_log reads it up to the last row flushed.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml

from ur_surface.log import (
    TICK_COLUMNS,
    LogWriter,
    flat_names,
    journal_dtype,
    load_log,
    typed_dtype,
)

ROOT = Path(__file__).resolve().parents[1]
COLUMNS = (("t", 1, "f"), ("phase", 1, "i"), ("miss", 1, "b"), ("pose", 6, "f"))
CONFIG_YAML = "robot:\n  gain: 300.0\n"


def fill_row(w: LogWriter, k: int) -> None:
    """Row ``k``: t = k * 0.002, phase = k % 9, miss = k odd, pose = k + [0..5] / 10."""
    w.row[w.index("t")] = 0.002 * k
    w.row[w.index("phase")] = k % 9
    w.row[w.index("miss")] = k % 2
    w.view("pose")[:] = k + np.arange(6) / 10.0


def check_rows(ticks: np.ndarray, n: int) -> None:
    k = np.arange(n)
    np.testing.assert_array_equal(ticks["t"], 0.002 * k)
    np.testing.assert_array_equal(ticks["phase"], k % 9)
    np.testing.assert_array_equal(ticks["miss"], k % 2 == 1)
    for i in range(6):
        np.testing.assert_array_equal(ticks[f"pose_{i}"], k + i / 10.0)


def test_column_layout() -> None:
    names = [n for n, _ in flat_names(TICK_COLUMNS)]
    assert names[:3] == ["t", "host_time", "phase"]
    assert [n for n in names if n.startswith("tcp_pose_base")] == [
        f"tcp_pose_base_{i}" for i in range(6)
    ]
    assert len(names) == len(set(names)) == sum(w for _, w, _ in TICK_COLUMNS)
    typed = typed_dtype(TICK_COLUMNS)
    assert typed["phase"] == np.int32 and typed["deadline_miss"] == np.bool_
    assert typed["wrench_ext_base_2"] == np.float64
    assert all(journal_dtype(TICK_COLUMNS)[n] == np.float64 for n in names)


def test_write_and_close_gives_an_npz_numpy_reads(tmp_path: Path) -> None:
    stem = tmp_path / "logs" / "run1"
    w = LogWriter(stem, COLUMNS, config_yaml=CONFIG_YAML, meta={"estimator": "rgd"},
                  ring_rows=256, flush_interval=0.005)
    w.start()
    assert w.journal_path.exists() and w.sidecar_path.exists()
    n = 2000  # more than the ring: the writer thread must keep draining it
    for k in range(n):
        fill_row(w, k)
        while not w.commit():  # ring full: give the writer thread a moment
            w.dropped -= 1  # (this test waits instead of dropping)
            threading.Event().wait(0.001)
    latest = w.latest()
    assert latest is not None and latest[0] == 0.002 * (n - 1)
    path = w.close({"fault": 0, "message": "completed"})
    assert path == stem.with_suffix(".npz") and path.exists()
    assert not w.journal_path.exists() and not w.sidecar_path.exists()
    with np.load(path) as data:  # plain numpy, no pickle
        assert set(data.files) == {"ticks", "config", "versions", "meta"}
        ticks = data["ticks"]
        assert ticks.dtype == typed_dtype(COLUMNS)
        check_rows(ticks, n)
        assert yaml.safe_load(str(data["config"])) == {"robot": {"gain": 300.0}}
        versions = json.loads(str(data["versions"]))
        assert versions["numpy"] == np.__version__ and "python" in versions
        meta = json.loads(str(data["meta"]))
    assert meta["estimator"] == "rgd" and meta["message"] == "completed"
    assert meta["rows"] == n and meta["dropped_rows"] == 0
    assert meta["columns"] == [list(c) for c in COLUMNS]
    log = load_log(path)
    assert log.complete and log.config == {"robot": {"gain": 300.0}}
    check_rows(log.ticks, n)
    assert log.vector("pose").shape == (n, 6)
    np.testing.assert_array_equal(log.vector("pose")[:, 3], np.arange(n) + 0.3)
    assert log.vector("t").shape == (n,)
    with pytest.raises(KeyError, match="no column 'force'"):
        log.vector("force")
    assert w.close() == path  # idempotent


@pytest.mark.parametrize("chunk", [7, 1000, 8192])
def test_close_converts_the_journal_in_chunks(tmp_path: Path, monkeypatch, chunk: int) -> None:
    # closing converts CONVERT_CHUNK_ROWS rows at a time (bounded memory on long runs): row
    # order and values must not depend on where the chunks end
    import ur_surface.log.journal as log_module  # where the converter reads it

    monkeypatch.setattr(log_module, "CONVERT_CHUNK_ROWS", chunk)
    w = LogWriter(tmp_path / "r", COLUMNS, ring_rows=4096).start()
    n = 2003
    for k in range(n):
        fill_row(w, k)
        assert w.commit()
    path = w.close()
    with np.load(path) as data:
        assert data["ticks"].shape == (n,) and data["ticks"].dtype == typed_dtype(COLUMNS)
        check_rows(data["ticks"], n)


def test_empty_run_gives_an_empty_table(tmp_path: Path) -> None:
    w = LogWriter(tmp_path / "r", COLUMNS).start()
    ticks = load_log(w.close()).ticks
    assert ticks.shape == (0,) and ticks.dtype == typed_dtype(COLUMNS)


def test_full_ring_drops_and_counts_rows(tmp_path: Path) -> None:
    w = LogWriter(tmp_path / "r", COLUMNS, ring_rows=256)
    results = []
    for k in range(300):  # the writer thread is not started: nothing drains the ring
        fill_row(w, k)
        results.append(w.commit())
    assert results.count(True) == 256 and not any(results[256:])
    assert w.dropped == 44 and w.rows == 256
    w.start()
    log = load_log(w.close())
    check_rows(log.ticks, 256)
    assert log.meta["dropped_rows"] == 44


def test_codes_and_flags_never_written(tmp_path: Path) -> None:
    w = LogWriter(tmp_path / "r", COLUMNS).start()
    w.row[w.index("t")] = 1.0  # phase and miss stay NaN in the staging row
    w.commit()
    ticks = load_log(w.close()).ticks
    assert ticks["phase"][0] == -1 and not ticks["miss"][0]


def test_close_without_start_still_writes_the_log(tmp_path: Path) -> None:
    w = LogWriter(tmp_path / "r", COLUMNS)
    for k in range(3):
        fill_row(w, k)
        w.commit()
    path = w.close()
    assert path == tmp_path / "r.npz"
    check_rows(load_log(path).ticks, 3)


def test_context_manager_closes(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError), LogWriter(tmp_path / "r", COLUMNS) as w:
        fill_row(w, 0)
        w.commit()
        raise RuntimeError("the loop crashed")
    log = load_log(tmp_path / "r.npz")
    assert log.complete and log.ticks.shape == (1,)


def test_journal_is_valid_while_the_writer_runs(tmp_path: Path) -> None:
    stem = tmp_path / "live"
    w = LogWriter(stem, COLUMNS, config_yaml=CONFIG_YAML, flush_interval=0.001).start()
    committed = 0
    seen = []
    for _ in range(60):
        for _ in range(25):
            fill_row(w, committed)
            assert w.commit()
            committed += 1
        log = load_log(stem)  # stem, .journal.npy and .npz names all work
        assert not log.complete and log.path == w.journal_path
        assert log.config_yaml == CONFIG_YAML and log.versions == w.versions
        rows = log.ticks.shape[0]
        assert rows <= committed
        check_rows(log.ticks, rows)  # never a partial or garbled row
        seen.append(rows)
    assert seen == sorted(seen) and seen[-1] > 0
    w.flush()
    assert load_log(w.journal_path).ticks.shape[0] == committed
    w.close()
    assert load_log(stem).complete and load_log(w.journal_path).complete


def test_partial_row_after_the_header_count_is_ignored(tmp_path: Path) -> None:
    """A kill between appending rows and rewriting the count leaves extra bytes: not read."""
    w = LogWriter(tmp_path / "r", COLUMNS).start()
    for k in range(10):
        fill_row(w, k)
        w.commit()
    w.flush()
    with open(w.journal_path, "ab") as f:
        f.write(b"\x01" * 37)  # part of a row
    log = load_log(tmp_path / "r")
    check_rows(log.ticks, 10)
    w.close()


CHILD = textwrap.dedent(
    """
    import os, sys, time
    import numpy as np
    sys.path.insert(0, {root!r})
    from ur_surface.log import LogWriter
    columns = (("t", 1, "f"), ("phase", 1, "i"), ("miss", 1, "b"), ("pose", 6, "f"))
    w = LogWriter({stem!r}, columns, config_yaml="robot: {{gain: 300.0}}\\n",
                  meta={{"estimator": "rgd"}}, flush_interval={flush})
    w.start()
    for k in range({n}):
        w.row[w.index("t")] = 0.002 * k
        w.row[w.index("phase")] = k % 9
        w.row[w.index("miss")] = k % 2
        w.view("pose")[:] = k + np.arange(6) / 10.0
        w.commit()
    mode = {mode!r}
    if mode == "wait":  # the writer thread's own flush covers every row; then wait for a kill
        while w._tail < w.rows:
            time.sleep(0.01)
        print("flushed", flush=True)
        time.sleep(60)
    elif mode == "exception":  # never closed: an uncaught exception ends the interpreter
        raise RuntimeError("crash")
    elif mode == "hard":  # no atexit, no flush: rows not yet flushed are lost
        os._exit(9)
    """
)


def run_child(tmp_path: Path, mode: str, n: int, flush: float = 0.01) -> subprocess.Popen:
    script = CHILD.format(root=str(ROOT), stem=str(tmp_path / "crash"), n=n, mode=mode,
                          flush=flush)
    return subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_killed_process_leaves_a_complete_journal(tmp_path: Path) -> None:
    proc = run_child(tmp_path, "wait", 3000)
    try:
        assert proc.stdout.readline().strip() == "flushed"
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    assert proc.returncode == -signal.SIGKILL
    assert not (tmp_path / "crash.npz").exists()
    log = load_log(tmp_path / "crash")
    assert not log.complete
    check_rows(log.ticks, 3000)
    assert log.ticks.dtype == typed_dtype(COLUMNS)
    assert log.config == {"robot": {"gain": 300.0}} and log.meta["estimator"] == "rgd"
    assert log.versions["numpy"] == np.__version__


def test_uncaught_exception_without_close_keeps_every_row(tmp_path: Path) -> None:
    # a long flush interval: only the exit hook can have written the rows
    proc = run_child(tmp_path, "exception", 5000, flush=30.0)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1 and "RuntimeError: crash" in err
    log = load_log(tmp_path / "crash.journal.npy")
    assert not log.complete
    check_rows(log.ticks, 5000)


def test_hard_exit_leaves_a_valid_journal(tmp_path: Path) -> None:
    proc = run_child(tmp_path, "hard", 5000, flush=30.0)
    proc.communicate(timeout=60)
    assert proc.returncode == 9
    log = load_log(tmp_path / "crash")
    assert log.ticks.shape[0] == 0  # nothing was flushed: empty, yet valid
    assert log.ticks.dtype == typed_dtype(COLUMNS)


def test_missing_log(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no log at"):
        load_log(tmp_path / "none.npz")
