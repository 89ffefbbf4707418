"""Reading a log back: the ``.npz`` of a closed run or the journal of a killed one."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ur_surface.log.journal import _typed

__all__ = ["RunLog", "load_log"]


@dataclass
class RunLog:
    """A log read back by :func:`load_log`."""

    path: Path
    ticks: np.ndarray  #: structured array, one row per tick
    config_yaml: str
    versions: dict[str, str]
    meta: dict[str, Any]
    complete: bool  #: False when read from the journal of a process that did not close it
    columns: list[str] = field(default_factory=list)

    def vector(self, name: str) -> np.ndarray:
        """Stack ``name_0..name_k`` into an (N, k) array (or return the scalar column (N,))."""
        names = self.ticks.dtype.names
        if name in names:
            return np.asarray(self.ticks[name])
        parts = [n for n in names if n.startswith(name + "_") and n[len(name) + 1 :].isdigit()]
        if not parts:
            raise KeyError(f"no column {name!r} in the log")
        parts.sort(key=lambda n: int(n[len(name) + 1 :]))
        return np.column_stack([self.ticks[n] for n in parts])

    @property
    def config(self) -> dict[str, Any]:
        """The embedded config as plain data."""
        import yaml

        return yaml.safe_load(self.config_yaml) or {}


def load_log(path: str | Path) -> RunLog:
    """Read a ``.npz`` log, or the journal a killed process left (``.journal.npy``/stem)."""
    p = Path(path)
    name = p.name
    if name.endswith(".npz") and p.exists():
        with np.load(p) as data:
            return RunLog(
                path=p,
                ticks=data["ticks"],
                config_yaml=str(data["config"]),
                versions=json.loads(str(data["versions"])),
                meta=json.loads(str(data["meta"])),
                complete=True,
                columns=list(data["ticks"].dtype.names),
            )
    for suffix in (".journal.npy", ".journal.json", ".npz"):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
            break
    stem = p.with_name(name)
    if stem.with_suffix(".npz").exists():
        return load_log(stem.with_suffix(".npz"))
    journal_path = Path(f"{stem}.journal.npy")
    if not journal_path.exists():
        raise FileNotFoundError(f"no log at {path} (looked for {stem}.npz and {journal_path})")
    sidecar_path = Path(f"{stem}.journal.json")
    side = json.loads(sidecar_path.read_text()) if sidecar_path.exists() else {}
    meta = side.get("meta", {})
    journal = np.load(journal_path)
    columns = meta.get("columns")
    ticks = _typed(journal, [tuple(c) for c in columns]) if columns else journal
    return RunLog(
        path=journal_path,
        ticks=ticks,
        config_yaml=side.get("config", ""),
        versions=side.get("versions", {}),
        meta=meta,
        complete=False,
        columns=list(ticks.dtype.names),
    )
