"""Parameter ranges on the command line: ``KEY=LOW:HIGH[:log|lin][:N]``.

The one parser of ``ur-surface tune --param KEY=LOW:HIGH[:log|lin]`` (searched between the
bounds) and ``ur-surface replay --sweep KEY=LOW:HIGH[:log|lin][:N]`` (N values from LOW to
HIGH). A log range needs ``LOW > 0``; the bounds are finite with ``LOW < HIGH``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Range", "parse_range"]


@dataclass(frozen=True)
class Range:
    """One parameter's range: ``low <= value <= high``, on a log scale if ``log``."""

    key: str  #: as given: ``gamma`` or a dotted config key (``controller.position.d_contact``)
    low: float
    high: float
    log: bool
    count: int | None = None  #: number of values (``:N``), when the option takes one

    def grid(self) -> tuple[float, ...]:
        """The ``count`` values from ``low`` to ``high``, geometric if ``log`` else linear."""
        space = np.geomspace if self.log else np.linspace
        return tuple(float(x) for x in space(self.low, self.high, self.count))


def parse_range(text: str, option: str, *, default_log: bool, example: str,
                default_count: int | None = None) -> Range:
    """Parse ``KEY=LOW:HIGH[:log|lin]``, with ``[:N]`` when ``default_count`` is given.

    Parameters
    ----------
    text : str
        The option's value, e.g. ``gamma=0.1:1000:log:20``.
    option : str
        The option's name for the messages (``"--sweep"``).
    default_log : bool
        Scale when ``text`` names none: log if True, linear if False.
    example : str
        A valid value, shown in the message of a malformed one.
    default_count : int, optional
        Number of values when ``text`` gives no ``:N``; None: the option takes no count.

    Returns
    -------
    Range

    Raises
    ------
    ValueError
        A malformed value, bounds not finite or not ``LOW < HIGH``, a log range with
        ``LOW <= 0`` or fewer than two values; the message starts with ``option`` and says
        what is expected.
    """
    counted = default_count is not None
    syntax = "KEY=LOW:HIGH[:log|lin]" + ("[:N]" if counted else "")
    malformed = ValueError(f"{option} {text!r}: expected {syntax}, e.g. {example}")
    if "=" not in text:
        raise malformed
    key, spec = (s.strip() for s in text.split("=", 1))
    parts = spec.split(":")
    if not key or not 2 <= len(parts) <= (4 if counted else 3):
        raise malformed
    scale = parts[2] if len(parts) > 2 else ("log" if default_log else "lin")
    try:
        low, high = float(parts[0]), float(parts[1])
        count = int(parts[3]) if len(parts) > 3 else default_count
    except ValueError:
        raise malformed from None
    if scale not in ("log", "lin") or (counted and count < 2):
        raise malformed
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise ValueError(f"{option} {text!r}: LOW and HIGH must be finite with LOW < HIGH")
    if scale == "log" and low <= 0.0:
        raise ValueError(f"{option} {text!r}: a log range needs LOW > 0")
    return Range(key, low, high, scale == "log", count)
