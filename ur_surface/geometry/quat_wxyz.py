"""Scalar-first quaternions ``(w, x, y, z)`` on Python floats, for per-tick checks."""

from __future__ import annotations

import math

__all__ = [
    "closest_rotvec",
    "quat_wxyz_angle",
    "quat_wxyz_from_rotvec",
    "quat_wxyz_multiply",
    "quat_wxyz_slerp_toward",
    "quat_wxyz_z_axis",
    "rotvec_from_quat_wxyz",
    "vector_angle",
]


# --- scalar quaternions on tuples, for allocation-free per-tick checks -----------------------
# These take and return plain floats / tuples, with quaternions SCALAR-FIRST ``(w, x, y, z)``
# (unlike the array functions in ``rotation``, which follow scipy's scalar-last order).
# Non-finite input gives NaN output, never a silent zero: callers compare with
# ``not angle <= limit`` so that NaN fails closed.

_NAN_QUAT = (math.nan, math.nan, math.nan, math.nan)


def quat_wxyz_from_rotvec(rx: float, ry: float, rz: float) -> tuple[float, float, float, float]:
    """Unit quaternion ``(w, x, y, z)`` of the rotation vector ``(rx, ry, rz)`` [rad].

    NaN if the vector is not finite or its norm overflows.
    """
    theta = math.hypot(rx, ry, rz)
    if not math.isfinite(theta):
        return _NAN_QUAT
    if theta < 1e-9:
        return (1.0 - theta * theta / 8.0, 0.5 * rx, 0.5 * ry, 0.5 * rz)
    s = math.sin(0.5 * theta) / theta
    return (math.cos(0.5 * theta), s * rx, s * ry, s * rz)


def quat_wxyz_multiply(a: tuple, b: tuple) -> tuple[float, float, float, float]:
    """Hamilton product ``a b`` of quaternions ``(w, x, y, z)`` (the rotation ``R_a R_b``)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def quat_wxyz_angle(a: tuple, b: tuple) -> float:
    """Angle [rad] in [0, pi] of the rotation taking unit quaternion ``a`` to ``b``.

    NaN if either is NaN.
    """
    d = abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])
    if d < 1.0:
        return 2.0 * math.acos(d)
    return 0.0 if d >= 1.0 else math.nan


def quat_wxyz_z_axis(q: tuple) -> tuple[float, float, float]:
    """Third column of the rotation matrix of ``q`` (a tool z-axis in base coordinates)."""
    w, x, y, z = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


def vector_angle(a: tuple, b: tuple) -> float:
    """Angle [rad] between two unit 3-vectors given as tuples (atan2: exact near 0 and pi)."""
    c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    cx = a[1] * b[2] - a[2] * b[1]
    cy = a[2] * b[0] - a[0] * b[2]
    cz = a[0] * b[1] - a[1] * b[0]
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), c)


def quat_wxyz_slerp_toward(a: tuple, b: tuple, max_angle: float) -> tuple[tuple, bool]:
    """Rotate from ``a`` towards ``b`` by at most ``max_angle`` [rad] along the shortest arc.

    Returns ``(q, clamped)``: ``b`` (or ``-b``) itself when it is within ``max_angle``.
    """
    d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    if d < 0.0:  # shortest arc: use -b
        b = (-b[0], -b[1], -b[2], -b[3])
        d = -d
    angle = 2.0 * math.acos(min(1.0, d))
    if angle <= max_angle:
        return b, False
    half = 0.5 * angle
    t = max_angle / angle
    sin_half = math.sin(half)
    wa = math.sin((1.0 - t) * half) / sin_half
    wb = math.sin(t * half) / sin_half
    q = tuple(wa * a[i] + wb * b[i] for i in range(4))
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n), True


def closest_rotvec(
    rx: float, ry: float, rz: float, px: float, py: float, pz: float
) -> tuple[float, float, float]:
    """Return ``r`` or its equivalent ``r - 2 pi r/|r|``, whichever is closer to ``p``.

    Both are the same rotation; ``r`` is returned when they are equally close or when
    ``|r| < 1e-9``. Near an angle of pi (a tool pointing down) the principal rotation vector
    flips sign between ticks; this keeps a stream of UR poses continuous.
    """
    th = math.sqrt(rx * rx + ry * ry + rz * rz)
    if th < 1e-9:
        return rx, ry, rz
    k = (th - 2.0 * math.pi) / th
    ax, ay, az = rx * k, ry * k, rz * k
    dx, dy, dz = rx - px, ry - py, rz - pz  # squares as products: no pow() call per tick
    ex, ey, ez = ax - px, ay - py, az - pz
    d_main = dx * dx + dy * dy + dz * dz
    d_alt = ex * ex + ey * ey + ez * ez
    if d_alt < d_main:
        return ax, ay, az
    return rx, ry, rz


def rotvec_from_quat_wxyz(
    q: tuple, px: float, py: float, pz: float
) -> tuple[float, float, float]:
    """Rotation vector [rad] of ``q`` ``(w, x, y, z)``, the equivalent closest to ``p``.

    See :func:`closest_rotvec`.
    """
    w, x, y, z = q
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return 2.0 * x, 2.0 * y, 2.0 * z
    k = 2.0 * math.atan2(s, w) / s
    return closest_rotvec(k * x, k * y, k * z, px, py, pz)
