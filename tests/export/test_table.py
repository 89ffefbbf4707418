"""Parquet and CSV export read back equal to the ``.npz`` columns."""

from __future__ import annotations

import csv
import json
import sys

import numpy as np
import pyarrow.parquet as pq

from ur_surface.export.table import write_csv, write_parquet
from ur_surface.log import load_log


def _assert_equal_columns(ticks: np.ndarray, columns: dict[str, np.ndarray]) -> None:
    assert list(columns) == list(ticks.dtype.names)
    for name in ticks.dtype.names:
        want, got = ticks[name], columns[name]
        assert got.dtype == want.dtype, name
        # NaN where the log has NaN (never zero), bit-equal elsewhere
        np.testing.assert_array_equal(got, want, err_msg=name)


def test_parquet_read_by_pyarrow_equals_the_npz_columns(mock_log_path, tmp_path):
    log = load_log(mock_log_path)
    out = tmp_path / "run.parquet"
    assert write_parquet(log, out) == len(log.ticks)
    table = pq.read_table(out)
    assert table.num_rows == len(log.ticks)
    _assert_equal_columns(log.ticks, {n: table[n].to_numpy() for n in table.column_names})
    assert np.isnan(log.ticks["desired_pose_base_0"]).any()  # NaN rows were compared
    meta = table.schema.metadata
    assert meta[b"ur_surface.config"].decode() == log.config_yaml
    assert json.loads(meta[b"ur_surface.meta"])["estimator"] == "rgd"


def test_csv_reads_back_equal_to_the_npz_columns(mock_log_path, tmp_path):
    log = load_log(mock_log_path)
    out = tmp_path / "run.csv"
    assert write_csv(log, out) == len(log.ticks)
    with open(out, newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    assert len(body) == len(log.ticks)
    columns = {}
    for j, name in enumerate(header):
        kind = log.ticks.dtype[name]
        text = [r[j] for r in body]
        if kind == np.bool_:
            assert set(text) <= {"True", "False"}
            columns[name] = np.array([v == "True" for v in text])
        else:
            columns[name] = np.array(text, dtype=float).astype(kind)
    _assert_equal_columns(log.ticks, columns)


def test_unknown_values_stay_nan_in_csv(faulted_log_path, tmp_path):
    log = load_log(faulted_log_path)
    out = tmp_path / "f.csv"
    write_csv(log, out)
    header, *body = out.read_text().splitlines()
    assert len(body) == 10
    j = header.split(",").index("normal_true_0")
    assert all(line.split(",")[j] == "nan" for line in body)


def test_csv_without_pyarrow_has_the_same_values(mock_log_path, tmp_path, monkeypatch):
    # the standard-library writer (no export extra) and pyarrow's write the same table
    log = load_log(mock_log_path)
    fast, slow = tmp_path / "fast.csv", tmp_path / "slow.csv"
    write_csv(log, fast)
    monkeypatch.setitem(sys.modules, "pyarrow.csv", None)  # import fails: the fallback
    write_csv(log, slow)
    with open(fast, newline="") as a, open(slow, newline="") as b:
        rows_a, rows_b = list(csv.reader(a)), list(csv.reader(b))
    assert rows_a[0] == rows_b[0] == list(log.ticks.dtype.names)
    assert len(rows_a) == len(rows_b) == len(log.ticks) + 1
    as_float = {"True": 1.0, "False": 0.0}
    for ra, rb in zip(rows_a[1:], rows_b[1:], strict=True):
        va = np.array([as_float.get(v, v) for v in ra], dtype=float)
        vb = np.array([as_float.get(v, v) for v in rb], dtype=float)
        np.testing.assert_array_equal(va, vb)  # NaN equal to NaN
        assert [v in as_float for v in ra] == [v in as_float for v in rb]
