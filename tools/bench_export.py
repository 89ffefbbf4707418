"""Time of ``ur-surface export --format csv`` (and parquet) on a synthetic log of a long run.

    python tools/bench_export.py [--seconds 60]

Builds a log of the servo loop's columns (``TICK_COLUMNS``, random values, NaN in a few
columns, as many rows as ``--seconds`` at 500 Hz give) and times the CSV writer with pyarrow
(the ``export`` extra), the standard-library fallback, and Parquet, each once into a
temporary folder. Prints seconds and the speed-up; compare within one run (shared machine).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from unittest import mock

import numpy as np

from ur_surface.export.table import write_csv, write_parquet
from ur_surface.log import TICK_COLUMNS, RunLog, flat_names, typed_dtype


def synthetic_log(rows: int) -> RunLog:
    rng = np.random.default_rng(0)
    ticks = np.empty(rows, dtype=typed_dtype(TICK_COLUMNS))
    for name, kind in flat_names(TICK_COLUMNS):
        if kind == "f":
            ticks[name] = rng.normal(size=rows)
        elif kind == "i":
            ticks[name] = rng.integers(0, 9, size=rows)
        else:
            ticks[name] = rng.random(rows) > 0.5
    ticks["normal_true_0"][::7] = np.nan
    return RunLog(path=Path("synthetic.npz"), ticks=ticks, config_yaml="", versions={},
                  meta={}, complete=True, columns=list(ticks.dtype.names))


def timed(fn, *args) -> float:
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="run length at 500 Hz (60)")
    args = ap.parse_args(argv)
    log = synthetic_log(round(args.seconds * 500.0))
    with tempfile.TemporaryDirectory(prefix="ur_surface_bench_export_") as tmp:
        out = Path(tmp)
        fast = timed(write_csv, log, out / "fast.csv")
        with mock.patch.dict(sys.modules, {"pyarrow.csv": None}):  # the fallback
            slow = timed(write_csv, log, out / "slow.csv")
        parquet = timed(write_parquet, log, out / "run.parquet")
        size = (out / "fast.csv").stat().st_size / 1e6
    print(f"{log.ticks.shape[0]} rows x {len(log.ticks.dtype.names)} columns "
          f"({args.seconds:g} s at 500 Hz), CSV {size:.0f} MB")
    print(f"csv (pyarrow)          {fast:6.2f} s")
    print(f"csv (standard library) {slow:6.2f} s   ({slow / fast:.1f}x the pyarrow time)")
    print(f"parquet (pyarrow)      {parquet:6.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
