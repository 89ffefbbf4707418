"""The tick table's columns and dtypes, and the package versions a log records."""

from __future__ import annotations

import importlib.metadata
import platform
from collections.abc import Sequence

import numpy as np

__all__ = [
    "TICK_COLUMNS",
    "Column",
    "flat_names",
    "journal_dtype",
    "package_versions",
    "typed_dtype",
]

#: A tick-table column (name, width, kind); kind "f" float64, "i" int32 code, "b" bool flag
Column = tuple[str, int, str]

TICK_COLUMNS: tuple[Column, ...] = (
    ("t", 1, "f"),
    ("host_time", 1, "f"),
    ("phase", 1, "i"),
    ("fault", 1, "i"),
    ("controller_status", 1, "i"),
    ("estimator_status", 1, "i"),
    ("backoff", 1, "b"),
    ("tcp_pose_base", 6, "f"),
    ("tcp_speed_base", 6, "f"),
    ("wrench_ext_base", 6, "f"),
    ("ft_raw_wrench", 6, "f"),
    ("speed_scaling", 1, "f"),
    ("contact_velocity_base", 3, "f"),
    ("normal_est", 3, "f"),
    ("excitation", 1, "f"),
    ("normal_true", 3, "f"),
    ("desired_pose_base", 6, "f"),
    ("compliant_pose_base", 6, "f"),
    ("command_pose_base", 6, "f"),
    ("path_normal_base", 3, "f"),
    ("dt", 1, "f"),
    ("compute_us", 1, "f"),
    ("period_us", 1, "f"),
    ("deadline_miss", 1, "b"),
)

_KIND_DTYPE = {"f": "<f8", "i": "<i4", "b": "?"}


def flat_names(columns: Sequence[Column]) -> list[tuple[str, str]]:
    """Flattened (name, kind) per scalar column: vectors become ``name_0..name_k``."""
    out: list[tuple[str, str]] = []
    for name, width, kind in columns:
        if width == 1:
            out.append((name, kind))
        else:
            out.extend((f"{name}_{i}", kind) for i in range(width))
    return out


def journal_dtype(columns: Sequence[Column]) -> np.dtype:
    """The journal's row dtype: every column float64 (the ring buffer's bytes)."""
    return np.dtype([(n, "<f8") for n, _ in flat_names(columns)])


def typed_dtype(columns: Sequence[Column]) -> np.dtype:
    """The final ``ticks`` dtype: float64, int32 codes and bool flags."""
    return np.dtype([(n, _KIND_DTYPE[k]) for n, k in flat_names(columns)])


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages a run depends on."""
    out = {"python": platform.python_version()}
    for dist in ("ur-surface", "numpy", "scipy", "pin", "ur-rtde", "PyYAML"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out

