"""The admittance input and the unrolled trapezoidal solves on Python floats."""

from __future__ import annotations

import numpy as np

__all__ = ["wrench_error"]


def wrench_error(
    wrench_ext_base: np.ndarray, f_d_base: np.ndarray, out: np.ndarray | None = None
) -> np.ndarray:
    """The admittance input ``[f_e; mu_e]`` (6,) [N, Nm], base axes.

    ``f_e = f_d + wrench_ext[:3]``, ``mu_e = wrench_ext[3:]`` (desired torque zero). See
    :mod:`ur_surface.admittance` for the signs.

    Parameters
    ----------
    wrench_ext_base : array-like, shape (6,)
        Wrench the environment exerts on the tool [N, Nm], base axes, at the TCP.
    f_d_base : array-like, shape (3,)
        Desired force the tool applies [N], base frame (``-f_desired * n_hat``).
    out : ndarray, shape (6,), optional
    """
    out = np.empty(6) if out is None else out
    np.add(f_d_base, wrench_ext_base[:3], out=out[:3])
    out[3:] = wrench_ext_base[3:]
    return out


def _implicit_rate(M, D, K, v0x, v0y, v0z, g0, g1, g2, h):
    """One trapezoidal velocity update on nested-list (3, 3) matrices, unrolled.

    ``(M + h/2 D + h^2/4 K) v1 = (M - h/2 D - h^2/4 K) v0 + h g`` with ``g = f - K x0`` (or
    ``mu - tau_el``), solved by cofactors. Returns ``(v1x, v1y, v1z, det)``; ``det`` is the
    determinant of the left-hand matrix (the caller refuses the step when it is 0 or not
    finite, and then ignores ``v1``). Unpacking raises ``ValueError``/``TypeError`` for a
    matrix that is not 3 x 3.
    """
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = M
    (d00, d01, d02), (d10, d11, d12), (d20, d21, d22) = D
    (k00, k01, k02), (k10, k11, k12), (k20, k21, k22) = K
    a = 0.5 * h
    c = 0.25 * h * h
    p00, p01, p02 = a * d00 + c * k00, a * d01 + c * k01, a * d02 + c * k02
    p10, p11, p12 = a * d10 + c * k10, a * d11 + c * k11, a * d12 + c * k12
    p20, p21, p22 = a * d20 + c * k20, a * d21 + c * k21, a * d22 + c * k22
    b0 = (m00 - p00) * v0x + (m01 - p01) * v0y + (m02 - p02) * v0z + h * g0
    b1 = (m10 - p10) * v0x + (m11 - p11) * v0y + (m12 - p12) * v0z + h * g1
    b2 = (m20 - p20) * v0x + (m21 - p21) * v0y + (m22 - p22) * v0z + h * g2
    s00, s01, s02 = m00 + p00, m01 + p01, m02 + p02
    s10, s11, s12 = m10 + p10, m11 + p11, m12 + p12
    s20, s21, s22 = m20 + p20, m21 + p21, m22 + p22
    c00 = s11 * s22 - s12 * s21
    c01 = s12 * s20 - s10 * s22
    c02 = s10 * s21 - s11 * s20
    det = s00 * c00 + s01 * c01 + s02 * c02
    if not (abs(det) > 1e-300 and det - det == 0.0):
        return 0.0, 0.0, 0.0, det
    inv = 1.0 / det
    c10 = s02 * s21 - s01 * s22
    c11 = s00 * s22 - s02 * s20
    c12 = s01 * s20 - s00 * s21
    c20 = s01 * s12 - s02 * s11
    c21 = s02 * s10 - s00 * s12
    c22 = s00 * s11 - s01 * s10
    return (
        (c00 * b0 + c10 * b1 + c20 * b2) * inv,
        (c01 * b0 + c11 * b1 + c21 * b2) * inv,
        (c02 * b0 + c12 * b1 + c22 * b2) * inv,
        det,
    )


def _aligned_constants(mf, mc, df, dc, kf, kc, h):
    """What :func:`_aligned_rate` needs of one part's Algorithm-2 gains and the step ``h`` [s].

    ``S = M + h/2 D + h^2/4 K`` has eigenvalue ``s_f = m_f + p_f`` across ``n`` (twice) and
    ``s_c = m_c + p_c`` along it (``p = h/2 d + h^2/4 k``), ``M - h/2 D - h^2/4 K`` likewise
    ``q_f = m_f - p_f`` and ``q_c = m_c - p_c``. Returns ``(k_f, k_c - k_f, det S, q_f,
    q_c - q_f, 1/s_f, 1/s_c - 1/s_f)``, the last two zero when ``det S`` is zero or not finite
    (the step is then refused). They change only with ``h`` and the gains: prepared once per
    (``h``, gains) by :meth:`Admittance.step_aligned_floats`, not every tick.
    """
    a = 0.5 * h
    c = 0.25 * h * h
    pf, pc = a * df + c * kf, a * dc + c * kc
    sf, sc = mf + pf, mc + pc
    det = sf * sf * sc
    qf = mf - pf
    if not (abs(det) > 1e-300 and det - det == 0.0):
        return kf, kc - kf, det, qf, (mc - pc) - qf, 0.0, 0.0
    isf = 1.0 / sf
    return kf, kc - kf, det, qf, (mc - pc) - qf, isf, 1.0 / sc - isf


def _aligned_rate(nx, ny, nz, n2, det, qf, dq, isf, du, v0x, v0y, v0z, g0, g1, g2, h):
    """:func:`_implicit_rate` for Algorithm-2 gains ``X = x_f I + (x_c - x_f) n n^T / |n|^2``.

    ``S^-1 b = b / s_f + (1/s_c - 1/s_f) (n.b) n / |n|^2`` and ``(M - P) v0 = q_f v0 +
    (q_c - q_f) (n.v0) n / |n|^2``, with the constants of :func:`_aligned_constants`
    (``det, qf, dq, isf, du``). Returns (v1..., det S).
    """
    if not (abs(det) > 1e-300 and det - det == 0.0):
        return 0.0, 0.0, 0.0, det
    r = dq * (nx * v0x + ny * v0y + nz * v0z) / n2  # (M - P) v0 = qf v0 + r n
    bx, by, bz = qf * v0x + r * nx + h * g0, qf * v0y + r * ny + h * g1, qf * v0z + r * nz + h * g2
    u = du * (nx * bx + ny * by + nz * bz) / n2
    return bx * isf + u * nx, by * isf + u * ny, bz * isf + u * nz, det


def _torque_input(mx, my, mz, ex, ey, ez, eta, yx, yy, yz):
    """The orientation step's input ``g = mu - 2 E^T Ko eps = mu - 2 (eta y + eps x y)``.

    ``y = Ko eps`` is the elastic torque at the start of the step; returns three floats.
    """
    return (mx - 2.0 * (eta * yx + ey * yz - ez * yy),
            my - 2.0 * (eta * yy + ez * yx - ex * yz),
            mz - 2.0 * (eta * yz + ex * yy - ey * yx))

