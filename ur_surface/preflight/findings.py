"""One result of a preflight check, and the pass/warn/fail table ``ur-surface check`` prints."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

PASS, WARN, FAIL = "pass", "warn", "fail"


@dataclass(frozen=True)
class Finding:
    """One checked item.

    ``item`` (short name), ``status`` (pass / warn / fail), ``detail`` (one line, what was found
    and, for a fail, what to do) and ``key``: the config key or the path row it is about (""
    when none).
    """

    item: str
    status: str
    detail: str
    key: str = ""

    def line(self) -> str:
        """``key: detail`` (the one line a refused run prints)."""
        return f"{self.key}: {self.detail}" if self.key else self.detail


def first_fail(findings: Iterable[Finding]) -> Finding | None:
    """The first failed finding, or None."""
    return next((f for f in findings if f.status == FAIL), None)


def table(findings: Iterable[Finding]) -> list[str]:
    """Aligned lines ``STATUS  item  detail`` (key in the detail)."""
    rows = list(findings)
    width = max((len(f.item) for f in rows), default=0)
    return [f"{f.status.upper():4}  {f.item:<{width}}  {f.line()}" for f in rows]
