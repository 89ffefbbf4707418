"""Per-tick measures of a run: in-plane error, path lag, angles, turn rate, tool tilt."""

from __future__ import annotations

import numpy as np

__all__ = [
    "TURN_RATE_SPAN",
    "along_path_lag",
    "angular_error",
    "in_plane_error",
    "tool_tilt",
    "turn_rate",
    "velocity",
]

#: The estimate's turn rate is taken over this time span [s] (500 Hz differences are noise).
TURN_RATE_SPAN = 0.1


def in_plane_error(
    actual_base: np.ndarray, desired_base: np.ndarray, plane_normal_base: np.ndarray
) -> np.ndarray:
    """``|(I - m m^T)(p_actual - p_desired)|`` per row: (N,3), (N,3), (3,)|(N,3) -> (N,) [m]."""
    return np.linalg.norm(_in_plane(actual_base, desired_base, plane_normal_base), axis=-1)


def _in_plane(actual: np.ndarray, desired: np.ndarray, plane_normal: np.ndarray) -> np.ndarray:
    m = np.asarray(plane_normal, dtype=float)
    m = m / np.linalg.norm(m, axis=-1, keepdims=True)
    e = np.asarray(actual, dtype=float) - np.asarray(desired, dtype=float)
    return e - np.sum(e * m, axis=-1, keepdims=True) * m


def along_path_lag(actual: np.ndarray, desired: np.ndarray, plane_normal: np.ndarray,
                   t: np.ndarray) -> np.ndarray:
    """In-plane error behind the desired path, ``-e_inplane . t_hat`` per row -> (N,) [m].

    ``t_hat`` is the desired path's unit tangent (from its time derivative); NaN where the
    desired path stands still (no direction).
    """
    vel = velocity(desired, t)
    speed = np.linalg.norm(vel, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        tangent = np.where(speed > 1e-6, vel / speed, np.nan)
    return -np.sum(_in_plane(actual, desired, plane_normal) * tangent, axis=1)


def velocity(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Time derivative of ``x`` (N, k) at times ``t`` (N,) -> (N, k).

    NaN where the time does not advance (a repeated controller timestamp) or with fewer than
    two rows.
    """
    x = np.asarray(x, dtype=float)
    if x.shape[0] < 2:
        return np.full(x.shape, np.nan)
    dx = np.gradient(x, axis=0)
    dt = np.gradient(np.asarray(t, dtype=float))[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(dt > 0, dx / dt, np.nan)


def angular_error(normal_est: np.ndarray, normal_true: np.ndarray) -> np.ndarray:
    """Riemannian distance on S^2 per row, (N, 3), (N, 3) -> (N,) [rad].

    Uses :func:`ur_surface.geometry.sphere_distance` (the one place for sphere geometry).
    """
    from ur_surface.geometry import sphere_distance

    est = np.asarray(normal_est, dtype=float)
    true = np.asarray(normal_true, dtype=float)
    est = est / np.linalg.norm(est, axis=1, keepdims=True)
    true = true / np.linalg.norm(true, axis=1, keepdims=True)
    return np.array([float(sphere_distance(a, b)) for a, b in zip(est, true, strict=True)])


def turn_rate(t: np.ndarray, normal: np.ndarray, span: float = TURN_RATE_SPAN) -> np.ndarray:
    """How fast a unit vector turns: (N,), (N, 3) -> (N,) [deg/s].

    The angle between ``normal[k]`` and ``normal[k - s]`` over their time difference, ``s``
    ticks ~ ``span`` [s]; NaN for the first ``s`` ticks.
    """
    out = np.full(t.shape, np.nan)
    if t.size < 2:
        return out
    s = max(1, round(span / float(np.median(np.diff(t)))))
    if t.size <= s:
        return out
    a, b = normal[s:], normal[:-s]
    c = np.clip(np.sum(a * b, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)),
                -1.0, 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        out[s:] = np.degrees(np.arccos(c)) / (t[s:] - t[:-s])
    return out


def tool_tilt(tcp_pose_base: np.ndarray, start_pose_base: np.ndarray) -> np.ndarray:
    """Angle of the tool z-axis from the start pose's: (N, 6), (6,) -> (N,) [rad].

    Poses [m, rad rotvec]; the quantity ``limits.max_tilt`` bounds.
    """
    from scipy.spatial.transform import Rotation

    z = Rotation.from_rotvec(tcp_pose_base[:, 3:]).apply([0.0, 0.0, 1.0])
    z0 = Rotation.from_rotvec(start_pose_base[3:]).apply([0.0, 0.0, 1.0])
    return np.arccos(np.clip(z @ z0, -1.0, 1.0))
