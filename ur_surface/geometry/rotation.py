"""Rotation conversions on arrays: scalar-last quaternions, matrices, rotation vectors."""

from __future__ import annotations

import math

import numpy as np

from ur_surface.geometry._arrays import _SMALL_ANGLE, _mat_out, _rows, _vec_out

__all__ = [
    "matrix_from_quat",
    "matrix_from_quat_wxyz",
    "matrix_from_quat_xyzw",
    "matrix_from_rotvec",
    "quat_from_matrix",
    "quat_from_rotvec",
    "quat_multiply",
    "quat_xyzw_from_matrix",
    "quat_xyzw_from_rotvec",
    "quat_xyzw_multiply",
    "rotvec_from_matrix",
    "rotvec_from_quat",
    "rotvec_from_quat_xyzw",
]


# --- rotation conversions for the hot path (tested against scipy's Rotation) ----------------


def quat_xyzw_multiply(p: np.ndarray, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Hamilton product ``p * q`` of scalar-last quaternions (rotation ``p`` after ``q``).

    Matches ``(Rotation.from_quat(p) * Rotation.from_quat(q)).as_quat()`` up to sign.
    ``out`` may alias ``p`` or ``q``.
    """
    px, py, pz, pw = p.tolist() if type(p) is np.ndarray else [float(c) for c in p]
    qx, qy, qz, qw = q.tolist() if type(q) is np.ndarray else [float(c) for c in q]
    out = np.empty(4) if out is None else out
    out[0] = pw * qx + px * qw + py * qz - pz * qy
    out[1] = pw * qy - px * qz + py * qw + pz * qx
    out[2] = pw * qz + px * qy - py * qx + pz * qw
    out[3] = pw * qw - px * qx - py * qy - pz * qz
    return out


def matrix_from_quat_xyzw(q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Rotation matrix of a scalar-last quaternion (normalised here; must be non-zero)."""
    x, y, z, w = q.tolist() if type(q) is np.ndarray else [float(c) for c in q]
    s = 2.0 / (x * x + y * y + z * z + w * w)
    xx, yy, zz = s * x * x, s * y * y, s * z * z
    xy, xz, yz = s * x * y, s * x * z, s * y * z
    wx, wy, wz = s * w * x, s * w * y, s * w * z
    out = _mat_out(out)
    out[0, 0] = 1.0 - yy - zz
    out[0, 1] = xy - wz
    out[0, 2] = xz + wy
    out[1, 0] = xy + wz
    out[1, 1] = 1.0 - xx - zz
    out[1, 2] = yz - wx
    out[2, 0] = xz - wy
    out[2, 1] = yz + wx
    out[2, 2] = 1.0 - xx - yy
    return out


def matrix_from_quat_wxyz(q: tuple, out: np.ndarray | None = None) -> np.ndarray:
    """Rotation matrix (3, 3) of a scalar-first quaternion ``(w, x, y, z)`` (normalised here)."""
    w, x, y, z = q
    return matrix_from_quat_xyzw((x, y, z, w), out)


def _quat_tuple_from_matrix(R: np.ndarray) -> tuple[float, float, float, float]:
    """Shepperd's method on floats: unit (x, y, z, w) with w >= 0."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = _rows(R)
    return _quat_from_elements(m00, m01, m02, m10, m11, m12, m20, m21, m22)


def _quat_from_elements(m00, m01, m02, m10, m11, m12, m20, m21, m22):
    """Shepperd's method on the nine elements (row-major): unit (x, y, z, w) with w >= 0."""
    tr = m00 + m11 + m22
    if tr >= m00 and tr >= m11 and tr >= m22:
        w = 0.5 * math.sqrt(1.0 + tr)
        k = 0.25 / w
        x, y, z = (m21 - m12) * k, (m02 - m20) * k, (m10 - m01) * k
    elif m00 >= m11 and m00 >= m22:
        x = 0.5 * math.sqrt(1.0 + m00 - m11 - m22)
        k = 0.25 / x
        w, y, z = (m21 - m12) * k, (m01 + m10) * k, (m02 + m20) * k
    elif m11 >= m22:
        y = 0.5 * math.sqrt(1.0 - m00 + m11 - m22)
        k = 0.25 / y
        w, x, z = (m02 - m20) * k, (m01 + m10) * k, (m12 + m21) * k
    else:
        z = 0.5 * math.sqrt(1.0 - m00 - m11 + m22)
        k = 0.25 / z
        w, x, y = (m10 - m01) * k, (m02 + m20) * k, (m12 + m21) * k
    inv = 1.0 / math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        inv = -inv
    return x * inv, y * inv, z * inv, w * inv


def quat_xyzw_from_matrix(R: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Scalar-last unit quaternion of a rotation matrix, with ``w >= 0``.

    Shepperd's method (the largest of w, x, y, z is computed from the diagonal), so it is
    accurate for every rotation. ``R`` must be a rotation matrix (not checked).
    """
    out = np.empty(4) if out is None else out
    out[0], out[1], out[2], out[3] = _quat_tuple_from_matrix(R)
    return out


def quat_xyzw_from_rotvec(rotvec: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Scalar-last unit quaternion of a rotation vector [rad] (axis * angle)."""
    rx, ry, rz = rotvec.tolist() if type(rotvec) is np.ndarray else [float(c) for c in rotvec]
    theta = math.sqrt(rx * rx + ry * ry + rz * rz)
    if theta < _SMALL_ANGLE:
        k = 0.5 - theta * theta / 48.0  # sin(theta/2)/theta
        w = 1.0 - theta * theta / 8.0
    else:
        k = math.sin(0.5 * theta) / theta
        w = math.cos(0.5 * theta)
    out = np.empty(4) if out is None else out
    out[0] = k * rx
    out[1] = k * ry
    out[2] = k * rz
    out[3] = w
    return out


def rotvec_from_quat_xyzw(q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Rotation vector [rad] of a scalar-last quaternion, angle in [0, pi].

    ``q`` and ``-q`` give the same answer (the one with ``w >= 0`` is used). At exactly pi the
    axis sign is the one of ``q``'s vector part.
    """
    x, y, z, w = q.tolist() if type(q) is np.ndarray else [float(c) for c in q]
    return _rotvec_into(x, y, z, w, out)


def _rotvec_into(x: float, y: float, z: float, w: float, out: np.ndarray | None) -> np.ndarray:
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    theta = 2.0 * math.atan2(s, w)
    k = theta / s if s > 0.0 else 0.0  # atan2 keeps theta/s accurate for tiny s
    out = _vec_out(out)
    out[0] = k * x
    out[1] = k * y
    out[2] = k * z
    return out


def matrix_from_rotvec(rotvec: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Rotation matrix of a rotation vector [rad] (Rodrigues' formula)."""
    rx, ry, rz = rotvec.tolist() if type(rotvec) is np.ndarray else [float(c) for c in rotvec]
    t2 = rx * rx + ry * ry + rz * rz
    theta = math.sqrt(t2)
    if theta < _SMALL_ANGLE:
        a = 1.0 - t2 / 6.0  # sin(t)/t
        b = 0.5 - t2 / 24.0  # (1 - cos t)/t^2
    else:
        a = math.sin(theta) / theta
        b = (1.0 - math.cos(theta)) / t2
    out = _mat_out(out)
    out[0, 0] = 1.0 - b * (ry * ry + rz * rz)
    out[1, 1] = 1.0 - b * (rx * rx + rz * rz)
    out[2, 2] = 1.0 - b * (rx * rx + ry * ry)
    bxy, bxz, byz = b * rx * ry, b * rx * rz, b * ry * rz
    out[0, 1] = bxy - a * rz
    out[1, 0] = bxy + a * rz
    out[0, 2] = bxz + a * ry
    out[2, 0] = bxz - a * ry
    out[1, 2] = byz - a * rx
    out[2, 1] = byz + a * rx
    return out


def rotvec_from_matrix(R: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Rotation vector [rad] of a rotation matrix, angle in [0, pi] (via Shepperd's quaternion).

    Near an angle of pi the vector's sign is ambiguous (both describe the same rotation); a
    caller that needs continuity over time must choose between ``r`` and
    ``r - 2 pi r / |r|`` itself.
    """
    x, y, z, w = _quat_tuple_from_matrix(R)
    return _rotvec_into(x, y, z, w, out)


#: the old, unsuffixed names of the scalar-last functions
quat_multiply = quat_xyzw_multiply
matrix_from_quat = matrix_from_quat_xyzw
quat_from_matrix = quat_xyzw_from_matrix
quat_from_rotvec = quat_xyzw_from_rotvec
rotvec_from_quat = rotvec_from_quat_xyzw
