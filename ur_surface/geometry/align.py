"""Algorithms 1 and 2: the tool z-axis and the admittance gains aligned to a normal."""

from __future__ import annotations

import math

import numpy as np

from ur_surface.geometry._arrays import _mat_out, _rows
from ur_surface.geometry.rotation import _quat_from_elements

__all__ = [
    "ALIGN_DEGENERATE_SIN",
    "align_gain_matrix",
    "align_z_quat_wxyz",
    "align_z_to_vector",
]

#: (the reference y-axis is within about 1e-6 rad of +-z_target).
ALIGN_DEGENERATE_SIN = 1e-6



# --- Algorithms 1 and 2 ---------------------------------------------------------------------


def align_z_to_vector(
    z_target_base: np.ndarray, R_ref_base: np.ndarray, out: np.ndarray | None = None
) -> np.ndarray:
    """Algorithm 1: a rotation whose z-axis is ``z_target_base``, as close to ``R_ref_base``.

    ``x_new = normalize(y_ref x z)``, ``y_new = z x x_new``: the new y-axis is the reference
    y-axis projected onto the plane orthogonal to ``z`` (so the tool keeps its "up" direction),
    and the result is the reference turned about the axis ``z_ref x z`` only when the reference
    y-axis is orthogonal to that axis; in general it is the rotation with the given z that keeps
    y closest to the reference y.

    Degenerate case (defined, tested): when the reference y-axis is parallel to ``z`` (within
    ``ALIGN_DEGENERATE_SIN``), the reference x-axis is used instead:
    ``y_new = normalize(z x x_ref)``, ``x_new = y_new x z``; since then ``x_ref`` is orthogonal
    to ``z``, the result keeps ``x_ref`` exactly.

    The surface convention calls this with ``-n_hat`` (the tool presses along its +z).

    Parameters
    ----------
    z_target_base : array-like, shape (3,)
        Target z-axis in the base frame (normalised here; must be non-zero).
    R_ref_base : array-like, shape (3, 3)
        Reference orientation, columns = reference axes in the base frame.
    out : ndarray, shape (3, 3), optional

    Returns
    -------
    ndarray, shape (3, 3)
        ``R_aligned_base``, a proper rotation matrix (columns x_new, y_new, z).
    """
    z = z_target_base
    zx, zy, zz = z.tolist() if type(z) is np.ndarray else [float(c) for c in z]
    xx, xy, xz, bx, by, bz, zx, zy, zz = _align_z_axes(zx, zy, zz, R_ref_base)
    out = _mat_out(out)
    out[0, 0], out[1, 0], out[2, 0] = xx, xy, xz
    out[0, 1], out[1, 1], out[2, 1] = bx, by, bz
    out[0, 2], out[1, 2], out[2, 2] = zx, zy, zz
    return out


def align_z_quat_wxyz(
    zx: float, zy: float, zz: float, R_ref_base: np.ndarray | tuple
) -> tuple[float, float, float, float]:
    """Algorithm 1 (:func:`align_z_to_vector`) on floats, returning a quaternion ``(w, x, y, z)``.

    The unit quaternion (``w >= 0``) of the aligned rotation instead of its matrix; base frame.
    ``R_ref_base`` (3, 3): an array, or its rows as three tuples of floats.
    """
    xx, xy, xz, bx, by, bz, zx, zy, zz = _align_z_axes(zx, zy, zz, R_ref_base)
    x, y, z, w = _quat_from_elements(xx, bx, zx, xy, by, zy, xz, bz, zz)
    return w, x, y, z


def _align_z_axes(zx: float, zy: float, zz: float, R_ref_base) -> tuple[float, ...]:
    """Algorithm 1's axes: ``(x_new, y_new, z)`` as nine floats (columns of the result)."""
    inv = 1.0 / math.sqrt(zx * zx + zy * zy + zz * zz)
    zx, zy, zz = zx * inv, zy * inv, zz * inv
    (rx, yx, _), (ry, yy, _), (rz, yz, _) = _rows(R_ref_base)
    ax, ay, az = yy * zz - yz * zy, yz * zx - yx * zz, yx * zy - yy * zx  # y_ref x z
    s = math.sqrt(ax * ax + ay * ay + az * az)
    if s > ALIGN_DEGENERATE_SIN:
        xx, xy, xz = ax / s, ay / s, az / s
        bx, by, bz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx  # z x x
    else:
        bx, by, bz = zy * rz - zz * ry, zz * rx - zx * rz, zx * ry - zy * rx  # z x x_ref
        s = math.sqrt(bx * bx + by * by + bz * bz)
        bx, by, bz = bx / s, by / s, bz / s
        xx, xy, xz = by * zz - bz * zy, bz * zx - bx * zz, bx * zy - by * zx  # y x z
    return xx, xy, xz, bx, by, bz, zx, zy, zz


def align_gain_matrix(
    n_base: np.ndarray, k_free: float, k_contact: float, out: np.ndarray | None = None
) -> np.ndarray:
    """Algorithm 2: ``K = k_free (I - n n^T) + k_contact n n^T``, aligned to the normal.

    ``K n = k_contact n`` and ``K t = k_free t`` for every ``t`` orthogonal to ``n``; ``K`` is
    symmetric, positive (semi)definite when both gains are positive (non-negative).

    The printed algorithm writes the constrained-direction projector as ``o^T o`` (line 7);
    with ``o`` the (3, 2) null-space basis of ``n`` that is the (2, 2) identity, not the
    projector ``n n^T = I - o o^T`` onto the normal, which is what is meant and used here.
    Lines 4-6 likewise add ``o o^T`` once (not twice). Which sign ``n`` has does not matter.

    Parameters
    ----------
    n_base : array-like, shape (3,)
        Normal estimate in the base frame (normalised here; must be non-zero).
    k_free, k_contact : float
        Gain in the plane of the surface and along the normal (stiffness [N/m], damping
        [N s/m], mass [kg], or their rotational counterparts).
    out : ndarray, shape (3, 3), optional

    Returns
    -------
    ndarray, shape (3, 3)
    """
    nx, ny, nz = n_base.tolist() if type(n_base) is np.ndarray else [float(c) for c in n_base]
    inv2 = 1.0 / (nx * nx + ny * ny + nz * nz)
    d = (k_contact - k_free) * inv2
    dx, dy, dz = d * nx, d * ny, d * nz
    xy, xz, yz = dx * ny, dx * nz, dy * nz
    out = _mat_out(out)
    out[0, 0] = k_free + dx * nx
    out[1, 1] = k_free + dy * ny
    out[2, 2] = k_free + dz * nz
    out[0, 1] = out[1, 0] = xy
    out[0, 2] = out[2, 0] = xz
    out[1, 2] = out[2, 1] = yz
    return out

