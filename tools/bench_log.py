"""Memory and time of closing a long run's log (the journal -> ``.npz`` conversion).

    /work/venv/bin/python tools/bench_log.py [--rows N] [--minutes M]

Fills a :class:`ur_surface.log.LogWriter` with the servo loop's columns (``TICK_COLUMNS``,
random values) through its ring and writer thread, as a run of ``--minutes`` at 500 Hz would
(or ``--rows``), then closes it. Prints the peak RSS before and after the close (the close's
own memory is the difference), the close time and the ``.npz`` size. Linux (``ru_maxrss``).
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time

import numpy as np

from ur_surface.log import CONVERT_CHUNK_ROWS, TICK_COLUMNS, LogWriter


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0, help="run length at 500 Hz (10)")
    ap.add_argument("--rows", type=int, help="rows instead of --minutes")
    args = ap.parse_args(argv)
    n = args.rows if args.rows is not None else round(args.minutes * 60.0 * 500.0)
    with tempfile.TemporaryDirectory(prefix="ur_surface_bench_log_") as tmp:
        w = LogWriter(os.path.join(tmp, "run"), TICK_COLUMNS, ring_rows=65536,
                      flush_interval=0.01).start()
        w.row[:] = np.random.default_rng(0).normal(size=w.row.shape)
        for k in range(n):
            w.row[0] = k
            while not w.commit():  # the ring is full: let the writer thread drain it
                w.dropped -= 1
                time.sleep(0.001)
        before = peak_rss_mb()
        t0 = time.perf_counter()
        path = w.close()
        close_s = time.perf_counter() - t0
        after = peak_rss_mb()
        size = os.path.getsize(path) / 1e6
    print(f"{n} rows x {w.row.size} columns (journal {n * w.row.size * 8 / 1e6:.0f} MB), "
          f"converted {CONVERT_CHUNK_ROWS} rows at a time")
    print(f"peak RSS before close {before:.0f} MB, after {after:.0f} MB "
          f"(close: +{after - before:.0f} MB); close {close_s:.2f} s; .npz {size:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
