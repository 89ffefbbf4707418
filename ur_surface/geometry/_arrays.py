"""Output-array helpers and the small-angle threshold shared by the geometry modules."""

from __future__ import annotations

import numpy as np

_SMALL_ANGLE = 1e-6  # [rad] below this, series expansions replace sin(x)/x and friends


def _vec_out(out: np.ndarray | None) -> np.ndarray:
    return np.empty(3) if out is None else out


def _mat_out(out: np.ndarray | None) -> np.ndarray:
    return np.empty((3, 3)) if out is None else out


def _rows(R) -> list | tuple:
    """Return a (3, 3) matrix as nested lists of Python floats.

    ``tolist`` for an ndarray: about 4x faster than indexing nine numpy scalars. A tuple of
    row tuples of floats (the paths' ``sample_floats``) is returned as it is.
    """
    if type(R) is tuple and type(R[0][0]) is float:
        return R
    return R.tolist() if type(R) is np.ndarray else [[float(c) for c in row] for row in R]

