"""A small single-writer ring of flat rows for a process without a servo-loop log."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["RowRing"]


class RowRing:
    """A small single-writer ring of flat rows whose newest row another thread reads.

    For a process without a servo-loop log (``ur-surface fake-robot``): the writer fills
    :attr:`row` and calls :meth:`commit` (a copy into the next slot, no allocation, no lock);
    the live view reads :meth:`latest`. Same layout as :class:`ur_surface.log.LogWriter` rows.
    """

    def __init__(self, columns: Sequence[tuple[str, int, str]], slots: int = 64) -> None:
        self.columns = tuple(columns)
        width = sum(w for _, w, _ in self.columns)
        self._where: dict[str, int | slice] = {}
        i = 0
        for name, w, _ in self.columns:
            self._where[name] = i if w == 1 else slice(i, i + w)
            i += w
        self.row = np.full(width, np.nan)  #: staging row, filled in place by the writer
        self._ring = np.full((slots, width), np.nan)
        self._n = slots
        self._head = 0

    def where(self, name: str) -> int | slice:
        """Index (scalar) or slice (vector) of a column in :attr:`row`."""
        return self._where[name]

    def commit(self) -> None:
        """Copy :attr:`row` into the next slot (writer side)."""
        self._ring[self._head % self._n] = self.row
        self._head += 1

    @property
    def rows(self) -> int:
        """Rows committed so far."""
        return self._head

    def latest(self) -> np.ndarray | None:
        """A copy of the newest committed row, or None before the first (reader side)."""
        head = self._head
        return None if head == 0 else self._ring[(head - 1) % self._n].copy()
