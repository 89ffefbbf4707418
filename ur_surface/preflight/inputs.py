"""Command-line inputs the commands check before they start: output directories, counts.

Each function returns "" when the input is usable, else the one line to print (the command
exits 2, nothing connected or started).
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path


def output_dir_problem(path: str | os.PathLike, what: str) -> str:
    """Check a directory the command will write into.

    It is created if missing (as the command would), and a file written and removed in it.
    ``what`` names it for the message (``--out``, ``--log-dir / log.directory``).
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        return f"{what} {p}: is a file, not a directory"
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"{what} {p}: cannot create it ({exc.strerror or exc})"
    try:
        with tempfile.TemporaryFile(dir=p):
            pass
    except OSError as exc:
        return f"{what} {p}: cannot write into it ({exc.strerror or exc})"
    return ""


def positive_seconds_problem(value: float | None, what: str) -> str:
    """A duration [s]: None (not given) or finite and > 0."""
    if value is None:
        return ""
    if not (math.isfinite(value) and value > 0.0):
        return f"{what}: expected a positive number of seconds (finite), got {value}"
    return ""


def count_problem(value: int | None, what: str, minimum: int = 1) -> str:
    """A count: None (not given) or at least ``minimum``."""
    if value is None or value >= minimum:
        return ""
    return f"{what}: expected at least {minimum}, got {value}"
