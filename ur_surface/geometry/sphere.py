"""The skew operator, the contact-point kinematics and the unit sphere S^2 (eq. 3, 2, 6)."""

from __future__ import annotations

import math

import numpy as np

from ur_surface.geometry._arrays import _SMALL_ANGLE, _mat_out, _rows, _vec_out

__all__ = [
    "contact_point_velocity",
    "riemannian_gradient",
    "skew",
    "sphere_distance",
    "sphere_exp",
    "sphere_log",
    "tangent_projector",
]


# --- skew operator and contact kinematics ---------------------------------------------------


def skew(w: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Skew-symmetric matrix ``S(w)`` of eq. 3, so that ``S(w) @ r == cross(w, r)``.

    Parameters
    ----------
    w : array-like, shape (3,)
    out : ndarray, shape (3, 3), optional

    Returns
    -------
    ndarray, shape (3, 3)
    """
    w1, w2, w3 = w.tolist() if type(w) is np.ndarray else [float(c) for c in w]
    out = _mat_out(out)
    out[0, 0] = 0.0
    out[0, 1] = -w3
    out[0, 2] = w2
    out[1, 0] = w3
    out[1, 1] = 0.0
    out[1, 2] = -w1
    out[2, 0] = -w2
    out[2, 1] = w1
    out[2, 2] = 0.0
    return out


def contact_point_velocity(
    tcp_speed_base: np.ndarray,
    R_tcp_base: np.ndarray,
    contact_offset_tcp: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Velocity of the contact point, eq. 2: ``p_c_dot = p_e_dot + S(w) R_e e_r``.

    Parameters
    ----------
    tcp_speed_base : array-like, shape (6,)
        TCP twist in the base frame, UR's ``actual_TCP_speed``: linear velocity of the TCP
        point [m/s] then angular velocity [rad/s].
    R_tcp_base : array-like, shape (3, 3)
        Orientation of the TCP frame in the base frame (``R_e`` of eq. 2).
    contact_offset_tcp : array-like, shape (3,)
        Contact point in the TCP frame [m] (``e_r``); zeros when the TCP is the tool tip.
    out : ndarray, shape (3,), optional

    Returns
    -------
    ndarray, shape (3,)
        Contact-point velocity in the base frame [m/s].
    """
    t, e = tcp_speed_base, contact_offset_tcp
    vx, vy, vz, wx, wy, wz = t.tolist() if type(t) is np.ndarray else [float(c) for c in t]
    ex, ey, ez = e.tolist() if type(e) is np.ndarray else [float(c) for c in e]
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = _rows(R_tcp_base)
    rx = r00 * ex + r01 * ey + r02 * ez
    ry = r10 * ex + r11 * ey + r12 * ez
    rz = r20 * ex + r21 * ey + r22 * ez
    out = _vec_out(out)
    out[0] = vx + wy * rz - wz * ry
    out[1] = vy + wz * rx - wx * rz
    out[2] = vz + wx * ry - wy * rx
    return out


# --- the unit sphere S^2 (eq. 6) ------------------------------------------------------------


def tangent_projector(v: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Projector onto the tangent plane at ``v``: ``P(v) = I - v v^T`` (eq. 4).

    ``v`` is assumed to be a unit vector, shape (3,). Returns shape (3, 3), symmetric.
    """
    v = np.asarray(v, dtype=float)
    out = _mat_out(out)
    np.multiply(v[:, None], v[None, :], out=out)
    np.negative(out, out=out)
    out[0, 0] += 1.0
    out[1, 1] += 1.0
    out[2, 2] += 1.0
    return out


def riemannian_gradient(
    p: np.ndarray, egrad: np.ndarray, out: np.ndarray | None = None
) -> np.ndarray:
    """Riemannian gradient on S^2 from a Euclidean one, eq. 11: ``egrad - (p^T egrad) p``.

    ``p`` unit, shape (3,); ``egrad`` shape (3,). The result is tangent at ``p``.
    """
    px, py, pz = p.tolist() if type(p) is np.ndarray else [float(c) for c in p]
    gx, gy, gz = egrad.tolist() if type(egrad) is np.ndarray else [float(c) for c in egrad]
    s = px * gx + py * gy + pz * gz
    out = _vec_out(out)
    out[0] = gx - s * px
    out[1] = gy - s * py
    out[2] = gz - s * pz
    return out


def sphere_exp(p: np.ndarray, v: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Exponential map of S^2: follow the great circle from ``p`` along tangent ``v``.

    ``Exp_p(v) = cos(|v|) p + sin(|v|) v / |v|``; ``p`` unit, ``v`` tangent at ``p`` (any
    normal component is ignored). The result is renormalised (unit to 1e-15).
    """
    px, py, pz = p.tolist() if type(p) is np.ndarray else [float(c) for c in p]
    vx, vy, vz = v.tolist() if type(v) is np.ndarray else [float(c) for c in v]
    s = px * vx + py * vy + pz * vz  # drop a normal component, if any
    vx -= s * px
    vy -= s * py
    vz -= s * pz
    theta = math.sqrt(vx * vx + vy * vy + vz * vz)
    if theta < _SMALL_ANGLE:
        c, k = 1.0 - 0.5 * theta * theta, 1.0 - theta * theta / 6.0
    else:
        c, k = math.cos(theta), math.sin(theta) / theta
    qx, qy, qz = c * px + k * vx, c * py + k * vy, c * pz + k * vz
    inv = 1.0 / math.sqrt(qx * qx + qy * qy + qz * qz)
    out = _vec_out(out)
    out[0] = qx * inv
    out[1] = qy * inv
    out[2] = qz * inv
    return out


def sphere_log(p: np.ndarray, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Logarithm map of S^2: the tangent vector at ``p`` whose exponential is ``q``.

    Its length is the Riemannian distance. For antipodal points (``q = -p``) the answer is not
    unique; this returns the length-pi vector towards the coordinate axis least aligned with
    ``p`` (deterministic).
    """
    px, py, pz = p.tolist() if type(p) is np.ndarray else [float(c) for c in p]
    qx, qy, qz = q.tolist() if type(q) is np.ndarray else [float(c) for c in q]
    c = px * qx + py * qy + pz * qz
    ux, uy, uz = qx - c * px, qy - c * py, qz - c * pz
    s = math.sqrt(ux * ux + uy * uy + uz * uz)
    out = _vec_out(out)
    if s < 1e-15:
        if c > 0.0:
            out[:] = 0.0
            return out
        # antipodal: pick the tangent direction towards the least aligned axis
        axis = np.zeros(3)
        axis[int(np.argmin(np.abs([px, py, pz])))] = 1.0
        d = axis - np.dot(axis, [px, py, pz]) * np.array([px, py, pz])
        out[:] = math.pi * d / np.linalg.norm(d)
        return out
    k = math.atan2(s, c) / s
    out[0] = k * ux
    out[1] = k * uy
    out[2] = k * uz
    return out


def sphere_distance(p: np.ndarray, q: np.ndarray) -> float:
    """Riemannian (great-circle) distance on S^2 [rad]: the paper's angular error.

    Computed as ``atan2(|p x q|, p . q)``: accurate for small and large angles alike, and
    independent of the lengths of ``p`` and ``q`` (non-zero).
    """
    px, py, pz = p.tolist() if type(p) is np.ndarray else [float(c) for c in p]
    qx, qy, qz = q.tolist() if type(q) is np.ndarray else [float(c) for c in q]
    cx, cy, cz = py * qz - pz * qy, pz * qx - px * qz, px * qy - py * qx
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), px * qx + py * qy + pz * qz)

