"""The search space of ``ur-surface tune``: ``--param KEY=LOW:HIGH[:log|lin]``, the overlay.

A key is an estimator parameter (``gamma``, ``v_min``: the tuned estimator's own table) or any
dotted config key (``controller.position.d_contact``). Every value a trial tries becomes a
``--set`` override on the user's config, so the config's own validation applies to it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from ur_surface.ranges import parse_range

__all__ = ["Param", "overlay", "parse_param"]


@dataclass(frozen=True)
class Param:
    """One searched parameter: ``low <= value <= high``, sampled on a log scale if ``log``."""

    key: str  #: as given: ``gamma`` or ``controller.position.d_contact``
    low: float
    high: float
    log: bool

    def config_key(self, estimator: str) -> str:
        """The dotted config key (``gamma`` -> ``estimator.rgd.gamma`` for ``rgd``)."""
        if "." in self.key:
            return self.key
        from ur_surface.config import ESTIMATOR_TABLES

        return f"estimator.{ESTIMATOR_TABLES.get(estimator, estimator)}.{self.key}"

    def override(self, estimator: str, value: float) -> str:
        """``--set`` text giving this parameter ``value``."""
        return f"{self.config_key(estimator)}={value!r}"


def parse_param(text: str) -> Param:
    """Parse ``KEY=LOW:HIGH[:log|lin]`` (linear unless ``log``); ValueError says what is expected.

    The syntax is :func:`ur_surface.ranges.parse_range`'s, shared with ``replay --sweep``.
    """
    r = parse_range(text, "--param", default_log=False, example="gamma=1:1000:log")
    return Param(r.key, r.low, r.high, r.log)


def overlay(estimator: str, params: Iterable[Param], values: Mapping[str, float]) -> dict:
    """The nested config mapping that sets ``estimator`` and each parameter's value (a YAML
    overlay: keys not in it keep the base config's values).
    """
    out: dict[str, Any] = {"estimator": {"name": estimator}}
    for p in params:
        node = out
        parts = p.config_key(estimator).split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = float(values[p.key])
    return out
