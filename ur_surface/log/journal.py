"""The always-valid ``.npy`` journal and its conversion into the ``.npz`` log."""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ur_surface.log.columns import Column, flat_names, typed_dtype

__all__ = ["CONVERT_CHUNK_ROWS"]

_MAGIC_V1 = b"\x93NUMPY\x01\x00"
_MAGIC_V2 = b"\x93NUMPY\x02\x00"
_ROWS_WIDTH = 20  # digits reserved for the row count: the header never changes length


def _npy_header(dtype: np.dtype, rows: int) -> bytes:
    """A ``.npy`` header of fixed length for any row count below 10**19."""
    shape = f"({rows},".ljust(_ROWS_WIDTH + 2) + ")"
    text = f"{{'descr': {dtype.descr!r}, 'fortran_order': False, 'shape': {shape}, }}"
    body = text.encode("latin1")
    for magic, size_bytes in ((_MAGIC_V1, 2), (_MAGIC_V2, 4)):
        prefix = len(magic) + size_bytes
        total = -(-(prefix + len(body) + 1) // 64) * 64
        hlen = total - prefix
        if size_bytes == 2 and hlen > 0xFFFF:
            continue
        padded = body + b" " * (hlen - len(body) - 1) + b"\n"
        return magic + hlen.to_bytes(size_bytes, "little") + padded
    raise ValueError("too many columns for a .npy header")


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str))
    os.replace(tmp, path)


#: rows converted at a time when the journal becomes the ``.npz``: bounds the memory of
#: :meth:`LogWriter.close` (about 15 MB for the servo loop's ~120 columns), whatever the run's
#: length
CONVERT_CHUNK_ROWS = 8192


def _write_npz(path: Path, journal_path: Path, columns: Sequence[Column],
               extras: dict[str, np.ndarray]) -> None:
    """Write the compressed ``.npz``: what ``np.savez_compressed`` writes, one ``.npy`` per array.

    The journal is read and converted to typed rows :data:`CONVERT_CHUNK_ROWS` at a
    time, straight into the ``ticks`` member: closing a long run never holds it in memory.
    """
    fmt = np.lib.format
    dtype = typed_dtype(columns)
    with open(journal_path, "rb") as src, zipfile.ZipFile(
        path, "w", compression=zipfile.ZIP_DEFLATED, allowZip64=True
    ) as zf:
        read_header = {(1, 0): fmt.read_array_header_1_0, (2, 0): fmt.read_array_header_2_0}
        version = fmt.read_magic(src)
        if version not in read_header:  # the writer only writes 1.0 / 2.0 headers
            raise ValueError(f"{journal_path}: not a journal (.npy format {version})")
        shape, fortran, j_dtype = read_header[version](src)
        if fortran or len(shape) != 1:
            raise ValueError(f"{journal_path}: not a journal (shape {shape})")
        n = shape[0]
        with zf.open("ticks.npy", "w", force_zip64=True) as fp:
            fmt.write_array_header_2_0(
                fp, {"descr": fmt.dtype_to_descr(dtype), "fortran_order": False, "shape": (n,)})
            for start in range(0, n, CONVERT_CHUNK_ROWS):
                count = min(CONVERT_CHUNK_ROWS, n - start)
                rows = np.fromfile(src, dtype=j_dtype, count=count)
                if rows.shape[0] != count:
                    raise ValueError(f"{journal_path}: {n} rows announced, file ends early")
                fp.write(_typed(rows, columns).tobytes())
        for name, arr in extras.items():
            with zf.open(f"{name}.npy", "w", force_zip64=True) as fp:
                fmt.write_array(fp, np.asanyarray(arr), allow_pickle=False)


def _typed(journal: np.ndarray, columns: Sequence[Column]) -> np.ndarray:
    """Journal rows -> typed rows: codes int32 (NaN -> -1), flags bool (NaN -> False)."""
    out = np.empty(journal.shape[0], dtype=typed_dtype(columns))
    kinds = dict(flat_names(columns))
    for name in out.dtype.names:
        col = np.asarray(journal[name])
        kind = kinds[name]
        if kind == "i":
            out[name] = np.where(np.isfinite(col), col, -1.0)
        elif kind == "b":
            out[name] = col > 0.5
        else:
            out[name] = col
    return out


