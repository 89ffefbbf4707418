"""Reading run logs for the report: columns, the follow phase, what the run's config says.

A follower log is what ``ur-surface run`` (and ``ur-surface sim``) writes, :mod:`ur_surface.log`;
a plate log is what ``ur-surface plate`` writes (``meta["role"] == "plate"``). Column names are
looked up through :data:`COLUMNS` (first present wins), so hand-made logs with the older names
still read.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ur_surface.feedforward import servo_lag_time
from ur_surface.phases import Phase

#: Column names this module reads (first present wins), after docs/design.md / ur_surface.log.
COLUMNS = {
    "time": ("t", "timestamp"),
    "host_time": ("host_time",),
    "phase": ("phase",),
    "tcp_pose": ("tcp_pose_base",),
    "desired_pose": ("desired_pose_base", "pose_desired_base", "desired_pose"),
    "normal_est": ("normal_est", "n_hat", "normal_estimate"),
    "normal_true": ("normal_true", "true_normal"),
    "plane_normal": ("path_normal_base", "path_plane_normal", "plane_normal", "path_normal"),
    "wrench": ("wrench_ext_base",),
    "excitation": ("excitation",),
    "controller_status": ("controller_status",),
}


class PlateLogError(ValueError):
    """A plate robot's log was given where a follower's log was expected."""

    def __init__(self, path: Path | str) -> None:
        super().__init__(
            f"{path} is the plate robot's log (ur-surface plate), not a follower's: give it "
            f"as --plate {path} together with the follower's log"
        )
        self.path = path


@dataclass(frozen=True)
class LoadedLog:
    """A log as this module needs it: the ``ticks`` array plus what identifies the run."""

    ticks: np.ndarray  #: structured array, one row per tick
    label: str  #: estimator name (``rgd``, ...) or the file stem
    follow_phase: int | None  #: value of ``phase`` during following (None: all ticks)
    meta: dict  #: the log's meta (JSON) or {}
    path: Path | None = None
    config: dict = field(default_factory=dict)  #: the run's resolved config ({}: unknown)

    @property
    def stem(self) -> str:
        """The log's file name without its suffixes (``paper_rgd`` of ``paper_rgd.npz``)."""
        if self.path is None:
            return self.label
        name = self.path.name
        for suffix in (".journal.npy", ".npz"):
            if name.endswith(suffix):
                return name[: -len(suffix)]
        return self.path.stem

    @property
    def is_plate_log(self) -> bool:
        """True for a plate robot's log (its meta says so, or it has no follower columns)."""
        if self.meta.get("role") == "plate":
            return True
        names = set(_names(self.ticks))
        return "motion_time" in names and "desired_pose_base_0" not in names


def load(path: str | Path) -> LoadedLog:
    """Read a run log (``.npz`` or an unfinished journal) via :func:`ur_surface.log.load_log`."""
    from ur_surface.log import load_log

    run_log = load_log(path)
    meta = dict(run_log.meta)
    config = _parse_config(run_log.config_yaml)
    return LoadedLog(
        ticks=run_log.ticks,
        label=_label(meta, config, Path(path)),
        follow_phase=_follow_code(meta, run_log.ticks),
        meta=meta,
        path=run_log.path,
        config=config,
    )


def load_follower(path: str | Path) -> LoadedLog:
    """:func:`load`, refusing a plate robot's log with :class:`PlateLogError`."""
    log = load(path)
    if log.is_plate_log:
        raise PlateLogError(path)
    return log


def _parse_config(text: str) -> dict:
    if not text:
        return {}
    try:
        import yaml

        cfg = yaml.safe_load(text)
    except Exception:  # the config only labels figures; never fail a report on it
        return {}
    return cfg if isinstance(cfg, dict) else {}


def _label(meta: dict, config: dict, path: Path) -> str:
    for key in ("estimator", "estimator_name"):
        if isinstance(meta.get(key), str):
            return meta[key]
    est = config.get("estimator")
    name = est.get("name") if isinstance(est, dict) else est
    return name if isinstance(name, str) else path.stem


def _follow_code(meta: dict, ticks: np.ndarray) -> int | None:
    """The ``phase`` code of following: from the log's meta, else ``ur_surface.phases.Phase``."""
    if "phase" not in _names(ticks):
        return None
    phases = meta.get("phases")
    if isinstance(phases, dict):
        for name, code in phases.items():
            if str(name).lower() == "follow":
                return int(code)
    if isinstance(phases, list):
        for i, name in enumerate(phases):
            if str(name).lower() == "follow":
                return i
    return int(Phase.FOLLOW)


def _names(ticks: np.ndarray) -> tuple[str, ...]:
    return ticks.dtype.names or ()


def has_columns(ticks: np.ndarray, key: str, n: int = 1) -> bool:
    """True when one of ``COLUMNS[key]`` is in ``ticks`` (``n`` > 1: ``name_0..name_{n-1}``)."""
    names = set(_names(ticks))
    for base in COLUMNS[key]:
        cols = [base] if n == 1 else [f"{base}_{i}" for i in range(n)]
        if all(c in names for c in cols):
            return True
    return False


def vector(ticks: np.ndarray, candidates: Sequence[str], n: int, what: str) -> np.ndarray:
    """Columns ``name_0..name_{n-1}`` of the first candidate name present -> ``(N, n)`` float."""
    names = set(_names(ticks))
    for base in candidates:
        cols = [f"{base}_{i}" for i in range(n)]
        if all(c in names for c in cols):
            return np.column_stack([np.asarray(ticks[c], dtype=float) for c in cols])
    raise KeyError(
        f"log has no {what} columns (looked for {', '.join(c + '_0..' for c in candidates)})"
    )


def scalar(ticks: np.ndarray, candidates: Sequence[str], what: str) -> np.ndarray:
    """The first candidate column present -> ``(N,)`` float."""
    names = set(_names(ticks))
    for c in candidates:
        if c in names:
            return np.asarray(ticks[c], dtype=float)
    raise KeyError(f"log has no {what} column (looked for {', '.join(candidates)})")


# --- what the run's config says (for subtitles and annotations) ----------------------------


def _get(cfg: dict, *keys: str) -> object:
    node: object = cfg
    for k in keys:
        if not isinstance(node, dict):
            return None
        node = node.get(k)
    return node


def _number(value: object) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def _gains(params: dict) -> dict[str, float | str]:
    """The estimator section's numbers and switches (a null, chosen by a switch, is left out)."""
    out: dict[str, float | str] = {}
    for k, v in params.items():
        if isinstance(v, bool):
            out[k] = "true" if v else "false"
        elif _number(v) is not None:
            out[k] = float(v)
    return out


def _feedforward_time(cfg: dict) -> float:
    """The lead the run used [s]: the key's value; null: the default (servo lag); absent: 0.

    Logs written before the feed-forward existed have no such key: their runs had no lead.
    """
    controller = _get(cfg, "controller")
    if not isinstance(controller, dict) or "feedforward_time" not in controller:
        return 0.0
    value = controller["feedforward_time"]
    if value is None:
        lookahead = _number(_get(cfg, "robot", "lookahead_time"))
        gain = _number(_get(cfg, "robot", "gain"))
        if lookahead is None or gain is None or gain <= 0.0:
            return 0.0
        return servo_lag_time(lookahead, gain)
    ff = _number(value)
    return ff if ff is not None and ff > 0.0 else 0.0


@dataclass(frozen=True)
class RunConfig:
    """The config values the report shows (None: not in the log's config)."""

    #: the run's estimator parameters (Table I names): numbers, and switches as ``true``/``false``
    estimator_gains: dict[str, float | str]
    desired_force: float | None  #: controller.desired_force [N]
    lookahead_time: float | None  #: robot.lookahead_time [s] (servoL's tracking delay)
    feedforward_time: float  #: controller.feedforward_time resolved [s]; 0: off or absent
    max_tilt: float | None  #: limits.max_tilt [rad]
    plate_amplitude: float | None  #: plate.amplitude [rad] (only when the plate moved)
    plate_frequency: float | None  #: plate.frequency [Hz]


def run_config(log: LoadedLog, plate_moved: bool) -> RunConfig:
    """The report's config values of ``log``; ``plate_moved``: a plate robot tilted the part."""
    cfg = log.config
    params = _get(cfg, "estimator", log.label)
    if not isinstance(params, dict):  # the dumped config spells rgd-re as rgd_re
        params = _get(cfg, "estimator", log.label.replace("-", "_"))
    gains = _gains(params) if isinstance(params, dict) else {}
    ff = _feedforward_time(cfg)
    return RunConfig(
        estimator_gains=gains,
        desired_force=_number(_get(cfg, "controller", "desired_force")),
        lookahead_time=_number(_get(cfg, "robot", "lookahead_time")),
        feedforward_time=ff,
        max_tilt=_number(_get(cfg, "limits", "max_tilt")),
        plate_amplitude=_number(_get(cfg, "plate", "amplitude")) if plate_moved else None,
        plate_frequency=_number(_get(cfg, "plate", "frequency")) if plate_moved else None,
    )
