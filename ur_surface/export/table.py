"""A run log's ``ticks`` table as Parquet (pyarrow) or CSV: one column per scalar.

The columns are exactly the log's (:data:`ur_surface.log.TICK_COLUMNS` flattened, vectors as
``name_0..name_k``), in its order, with its types: float64, int32 codes, bool flags. NaN stays
NaN (never zero).

Parquet (zstd) also carries the log's configuration, ``meta`` and ``versions`` in the schema's
key-value metadata (``ur_surface.config`` YAML, ``ur_surface.meta`` and ``ur_surface.versions``
JSON). CSV: a header line of column names, one line per row, floats written so that they read
back exactly (shortest round-trip form), NaN as ``nan``, flags as ``True``/``False``. With
``pyarrow`` installed (the ``export`` extra) pyarrow's CSV writer writes it, otherwise the
standard library's :mod:`csv` (the same values, 4 to 5 times slower: ``tools/bench_export.py``).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ur_surface.export import require
from ur_surface.log import RunLog

__all__ = ["write_csv", "write_parquet"]


def write_parquet(log: RunLog, path: str | Path) -> int:
    """Write the log's table to the Parquet file ``path`` (overwritten); returns the rows.

    Raises :class:`ur_surface.export.MissingExtraError` without ``pyarrow``.
    """
    pa = require("pyarrow", "export", "Parquet export")
    pq = require("pyarrow.parquet", "export", "Parquet export")
    ticks = log.ticks
    arrays = [pa.array(np.ascontiguousarray(ticks[name])) for name in ticks.dtype.names]
    metadata = {
        "ur_surface.config": log.config_yaml,
        "ur_surface.meta": json.dumps(log.meta, default=str),
        "ur_surface.versions": json.dumps(log.versions),
    }
    table = pa.Table.from_arrays(arrays, names=list(ticks.dtype.names), metadata=metadata)
    pq.write_table(table, Path(path), compression="zstd")
    return int(ticks.shape[0])


def write_csv(log: RunLog, path: str | Path) -> int:
    """Write the log's table to the CSV file ``path`` (overwritten); returns the rows."""
    try:
        import pyarrow as pa
        import pyarrow.compute as pc
        import pyarrow.csv as pa_csv
    except ImportError:
        return _write_csv_stdlib(log, path)
    ticks = log.ticks
    names = ticks.dtype.names
    options = pa_csv.WriteOptions(include_header=False, quoting_style="none")
    with open(Path(path), "wb") as fh:
        fh.write((",".join(names) + "\n").encode())  # plain identifiers, no quoting
        for start in range(0, ticks.shape[0], CSV_CHUNK_ROWS):
            part = ticks[start : start + CSV_CHUNK_ROWS]
            arrays = []
            for name in names:
                col = pa.array(np.ascontiguousarray(part[name]))
                arrays.append(pc.if_else(col, "True", "False") if part.dtype[name] == np.bool_
                              else col)
            pa_csv.write_csv(pa.Table.from_arrays(arrays, names=list(names)), fh, options)
    return int(ticks.shape[0])


#: rows converted at a time (bounds the memory of a long log's export)
CSV_CHUNK_ROWS = 65536


def _write_csv_stdlib(log: RunLog, path: str | Path) -> int:
    """:func:`write_csv` without pyarrow: the standard library's writer (``repr`` floats)."""
    ticks = log.ticks
    names = ticks.dtype.names
    chunk = 4096
    with open(Path(path), "w", newline="") as fh:
        out = csv.writer(fh, lineterminator="\n")
        out.writerow(names)
        for start in range(0, ticks.shape[0], chunk):
            part = ticks[start : start + chunk]
            columns = [part[name].tolist() for name in names]
            out.writerows(zip(*columns, strict=True))
    return int(ticks.shape[0])
