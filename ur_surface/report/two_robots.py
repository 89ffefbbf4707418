"""The plate log of a two-robot run: its true normal in the follower's base frame and time."""

from __future__ import annotations

import datetime as dt
from collections.abc import Sequence

import numpy as np

from ur_surface.report.logs import LoadedLog

__all__ = ["align_true_normal", "check_overlap", "plate_base_rotation"]


def align_true_normal(
    host_time: np.ndarray, plate_host_time: np.ndarray, plate_normal: np.ndarray
) -> np.ndarray:
    """The plate's true normal at the follower's host times: (N,), (M,), (M, 3) -> (N, 3).

    Componentwise linear interpolation in host time, renormalised to unit length (for the
    plate's 500 Hz samples this equals slerp to far below a micro-radian). Follower ticks
    outside the plate log's time span get NaN rows (excluded by :func:`run_errors`).
    """
    tp = np.asarray(plate_host_time, dtype=float)
    normal = np.asarray(plate_normal, dtype=float)
    ok = np.isfinite(tp) & np.all(np.isfinite(normal), axis=1)
    tp, normal = tp[ok], normal[ok]
    if tp.size < 2:
        raise ValueError("plate log has fewer than two valid samples")
    order = np.argsort(tp, kind="stable")
    tp, normal = tp[order], normal[order]
    t = np.asarray(host_time, dtype=float)
    out = np.column_stack([np.interp(t, tp, normal[:, i]) for i in range(3)])
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    out[(t < tp[0]) | (t > tp[-1])] = np.nan
    return out


def plate_base_rotation(plate: LoadedLog, base_pose_follower: Sequence[float] | None = None
                        ) -> np.ndarray:
    """Rotation (3, 3) of the plate robot's base frame in the follower's base frame.

    From ``base_pose_follower`` (6,) [m, rad rotvec] when given (the report's
    ``--plate-base-pose``), else from the plate log's meta ``base_pose_follower`` (written by
    ``ur-surface plate`` from ``plate.base_pose_follower`` and by the simulation from its cell).
    Raises ValueError when neither is known: the plate's normals are in its own base frame and
    can not be compared with the follower's estimate without it.
    """
    pose = base_pose_follower
    if pose is None:
        pose = plate.meta.get("base_pose_follower")
    if pose is None:
        raise ValueError(
            "the plate log does not say where the plate robot's base is in the follower's "
            "base frame: set plate.base_pose_follower when recording, or give --plate-base-pose"
        )
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (6,) or not np.all(np.isfinite(pose)):
        raise ValueError(f"plate base pose: expected 6 finite numbers, got {pose.tolist()}")
    from ur_surface.geometry import matrix_from_rotvec

    return matrix_from_rotvec(pose[3:])


def _utc(t: float) -> str:
    return dt.datetime.fromtimestamp(t, dt.UTC).strftime("%Y-%m-%d %H:%M:%S.%f")[:-3]


def _span(t: np.ndarray) -> tuple[float, float]:
    t = t[np.isfinite(t)]
    return (float(t.min()), float(t.max())) if t.size else (np.nan, np.nan)


def check_overlap(log: LoadedLog, follow_host: np.ndarray, plate: LoadedLog,
                  plate_host: np.ndarray) -> None:
    """Raise ValueError when the follower's follow phase and the plate log do not overlap.

    In host time; the message gives both spans.
    """
    a0, a1 = _span(follow_host)
    b0, b1 = _span(plate_host)
    if a1 >= b0 and b1 >= a0:
        return
    raise ValueError(
        f"the logs' times do not overlap: {log.stem} follows from {_utc(a0)} to {_utc(a1)} "
        f"UTC ({a1 - a0:.1f} s), the plate log {plate.stem} spans {_utc(b0)} to {_utc(b1)} "
        f"UTC ({b1 - b0:.1f} s) (host clocks; the two logs must be from one run, on one host "
        f"or NTP-synchronised hosts)"
    )
