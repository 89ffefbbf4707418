"""The admittance state, its step (eq. 16 and ref. [21]) and the compliant pose."""

from __future__ import annotations

import enum
import math

import numpy as np

from ur_surface.admittance.rates import (
    _aligned_constants,
    _aligned_rate,
    _implicit_rate,
    _torque_input,
)
from ur_surface.geometry import matrix_from_quat_xyzw, quat_wxyz_multiply, quat_xyzw_from_matrix

__all__ = ["Admittance", "AdmittanceStatus"]


class AdmittanceStatus(enum.IntEnum):
    """Outcome of the last :meth:`Admittance.step` (or construction / :meth:`Admittance.reset`)."""

    OK = 0  #: the step was taken
    INITIAL = 1  #: no step since construction or reset
    NON_FINITE = 2  #: refused: a NaN or inf in the wrench error or a gain matrix
    BAD_DT = 3  #: refused: dt not a finite number in (0, Admittance.MAX_DT]
    SINGULAR = 4  #: refused: M + dt/2 D + dt^2/4 K (position or orientation) not invertible

    @property
    def refused(self) -> bool:
        """True when the last step was refused (the state did not change)."""
        return self >= AdmittanceStatus.NON_FINITE



_OK = AdmittanceStatus.OK  # a module global: ``AdmittanceStatus.OK`` costs ~80 ns a tick

_ALIGNED_INPUT_ERROR = (
    "Admittance.step_aligned: wrench_error_base must be a (6,) ndarray, n_base a non-zero (3,) "
    "ndarray and each gain set six numbers"
)


def _read_only(values) -> np.ndarray:
    arr = np.array(values, dtype=float)
    arr.flags.writeable = False
    return arr


class Admittance:
    """Position (eq. 16) and quaternion orientation (ref. [21]) admittance, one step per tick.

    Holds the offsets of the compliant frame from the desired frame (see
    :mod:`ur_surface.admittance`), starts at rest with zero offset. Use::

        adm = Admittance()
        wrench_error(wrench_ext_base, f_d_base, out=w_err)          # per tick
        status = adm.step(w_err, Mp, Dp, Kp, Mo, Do, Ko, dt)
        # or, for gains aligned to n_hat by Algorithm 2 (m, d, k free/contact pairs):
        # status = adm.step_aligned(w_err, n_hat, (mf, mc, df, dc, kf, kc), (...), dt)
        adm.compliant_pose(p_d_base, R_d_base, p_c_base, R_c_base)  # fills the outs
    """

    MAX_DT = 1.0  #: [s] larger steps are refused (a stalled loop)

    def __init__(self) -> None:
        # the state, as floats (base frame): x_e, xd_e, q_e (x, y, z, w), omega_e
        self._xs = (0.0, 0.0, 0.0)
        self._vs = (0.0, 0.0, 0.0)
        self._qs = (0.0, 0.0, 0.0, 1.0)
        self._ws = (0.0, 0.0, 0.0)
        self._status = AdmittanceStatus.INITIAL
        # step_aligned_floats' constants, for the last (h, gains) (see _prepare)
        self._prepared_h = math.nan
        self._prepared_gains: tuple = (None, None)
        self._prepared_p = self._prepared_o = ()
        self.reset()

    # --- state ------------------------------------------------------------------------------
    @property
    def x_e(self) -> np.ndarray:
        """Position offset ``x_c - x_d`` (3,) [m], base frame (read-only copy)."""
        return _read_only(self._xs)

    @property
    def xd_e(self) -> np.ndarray:
        """Rate of the position offset (3,) [m/s], base frame (read-only copy)."""
        return _read_only(self._vs)

    @property
    def q_e(self) -> np.ndarray:
        """Orientation offset ``R_c R_d^T`` as a scalar-last unit quaternion (4,) (read-only)."""
        return _read_only(self._qs)

    @property
    def omega_e(self) -> np.ndarray:
        """Angular velocity of the orientation offset (3,) [rad/s], base frame (read-only)."""
        return _read_only(self._ws)

    @property
    def R_e(self) -> np.ndarray:  # noqa: N802 (the paper's name)
        """Orientation offset ``R_c R_d^T`` (3, 3), base frame (read-only copy)."""
        R = matrix_from_quat_xyzw(self._qs)
        R.flags.writeable = False
        return R

    @property
    def status(self) -> AdmittanceStatus:
        """:class:`AdmittanceStatus` of the last step (``INITIAL`` after construction/reset)."""
        return self._status

    def reset(
        self,
        x_e: np.ndarray | None = None,
        xd_e: np.ndarray | None = None,
        R_e: np.ndarray | None = None,
        omega_e: np.ndarray | None = None,
    ) -> None:
        """Set the state (zeros / identity for what is not given); not for the hot path.

        For a bumpless start, set ``x_e = p_actual - p_d`` and ``R_e = R_actual R_d^T`` so the
        compliant pose equals the measured one. Raises ``ValueError`` on non-finite or wrongly
        shaped arguments, or an ``R_e`` that is not a rotation matrix (to 1e-6).
        """
        def vec(name, value):
            arr = np.zeros(3) if value is None else np.asarray(value, dtype=float)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be a finite (3,) vector, got {value!r}")
            return arr

        x, xd, w = vec("x_e", x_e), vec("xd_e", xd_e), vec("omega_e", omega_e)
        if R_e is None:
            q = np.array([0.0, 0.0, 0.0, 1.0])
        else:
            R = np.asarray(R_e, dtype=float)
            if (
                R.shape != (3, 3)
                or not np.all(np.isfinite(R))
                or not np.allclose(R.T @ R, np.eye(3), atol=1e-6)
                or np.linalg.det(R) < 0.0
            ):
                raise ValueError(f"R_e must be a rotation matrix, got {R_e!r}")
            q = quat_xyzw_from_matrix(R)
        self._xs = tuple(x.tolist())
        self._vs = tuple(xd.tolist())
        self._ws = tuple(w.tolist())
        self._qs = tuple(q.tolist())
        self._status = AdmittanceStatus.INITIAL

    # --- the per-tick call ------------------------------------------------------------------
    # step is over 50 lines (a long signature and docstring; the solves unrolled on floats for
    # speed). Its plain NumPy reference: tests/test_admittance.py::
    # test_each_step_uses_the_documented_trapezoidal_rule_with_that_ticks_gains (np.linalg
    # .solve per tick), and tests/test_twins.py::test_float_step_equals_matrix_step.
    def step(
        self,
        wrench_error_base: np.ndarray,
        Mp: np.ndarray,
        Dp: np.ndarray,
        Kp: np.ndarray,
        Mo: np.ndarray,
        Do: np.ndarray,
        Ko: np.ndarray,
        dt: float,
    ) -> AdmittanceStatus:
        """Advance the admittance by ``dt`` under the wrench error (:mod:`ur_surface.admittance`).

        Parameters
        ----------
        wrench_error_base : ndarray, shape (6,)
            ``[f_e; mu_e]`` [N, Nm], base axes (:func:`wrench_error`), held over the step.
        Mp, Dp, Kp : ndarray, shape (3, 3)
            Position mass [kg], damping [N s/m], stiffness [N/m], base frame.
        Mo, Do, Ko : ndarray, shape (3, 3)
            Orientation inertia [kg m^2], damping [N m s/rad], stiffness [N m/rad], base frame.
        dt : float
            Step [s], in (0, MAX_DT].

        Returns
        -------
        AdmittanceStatus
            ``OK``, or why the step was refused (state unchanged).
        """
        try:
            if not 0.0 < dt <= self.MAX_DT:
                self._status = AdmittanceStatus.BAD_DT
                return self._status
        except TypeError:
            self._status = AdmittanceStatus.BAD_DT
            return self._status
        h = float(dt)
        try:
            fx, fy, fz, mx, my, mz = wrench_error_base.tolist()

            # position: trapezoidal rule on eq. 16
            x0x, x0y, x0z = self._xs
            v0x, v0y, v0z = self._vs
            K = Kp.tolist()
            (k00, k01, k02), (k10, k11, k12), (k20, k21, k22) = K
            v1x, v1y, v1z, det_p = _implicit_rate(
                Mp.tolist(), Dp.tolist(), K, v0x, v0y, v0z,
                fx - (k00 * x0x + k01 * x0y + k02 * x0z),
                fy - (k10 * x0x + k11 * x0y + k12 * x0z),
                fz - (k20 * x0x + k21 * x0y + k22 * x0z),
                h,
            )

            # orientation: elastic torque 2 E^T Ko eps at the start of the step
            ex, ey, ez, eta = self._qs
            w0x, w0y, w0z = self._ws
            K = Ko.tolist()
            (k00, k01, k02), (k10, k11, k12), (k20, k21, k22) = K
            yx = k00 * ex + k01 * ey + k02 * ez
            yy = k10 * ex + k11 * ey + k12 * ez
            yz = k20 * ex + k21 * ey + k22 * ez
            w1x, w1y, w1z, det_o = _implicit_rate(
                Mo.tolist(), Do.tolist(), K, w0x, w0y, w0z,
                *_torque_input(mx, my, mz, ex, ey, ez, eta, yx, yy, yz), h,
            )
        except (AttributeError, TypeError, ValueError):
            raise ValueError(
                "Admittance.step: wrench_error_base must be a (6,) ndarray and the gain "
                "matrices (3, 3) ndarrays"
            ) from None

        return self._commit(det_p, det_o, x0x, x0y, x0z, v0x, v0y, v0z, v1x, v1y, v1z,
                            ex, ey, ez, eta, w0x, w0y, w0z, w1x, w1y, w1z, h)

    def step_aligned(
        self,
        wrench_error_base: np.ndarray,
        n_base: np.ndarray,
        position_gains: tuple[float, float, float, float, float, float],
        orientation_gains: tuple[float, float, float, float, float, float],
        dt: float,
    ) -> AdmittanceStatus:
        """:meth:`step` for gains aligned to a normal by Algorithm 2, without building them.

        Each gain matrix is ``X = x_free (I - n n^T) + x_contact n n^T``; the six values per
        part are ``(m_free, m_contact, d_free, d_contact, k_free, k_contact)`` (Table II
        order of :class:`ur_surface.config.AxisGains` fields: m, d, k). The result equals
        :meth:`step` with the matrices of :func:`ur_surface.geometry.align_gain_matrix` (to
        rounding), about half the cost: the trapezoidal system ``M + h/2 D + h^2/4 K`` has
        the same structure, so it is solved in closed form (``1/s_free`` across ``n``,
        ``1/s_contact`` along it) instead of by cofactors, and nothing is converted from
        arrays. ``n_base`` (3,) is normalised here (non-zero). Refusals as in :meth:`step`.
        """
        try:
            fx, fy, fz, mx, my, mz = wrench_error_base.tolist()
            nx, ny, nz = n_base.tolist()
        except (AttributeError, TypeError, ValueError):
            raise ValueError(_ALIGNED_INPUT_ERROR) from None
        return self.step_aligned_floats(fx, fy, fz, mx, my, mz, nx, ny, nz,
                                        position_gains, orientation_gains, dt)

    def step_aligned_floats(
        self, fx: float, fy: float, fz: float, mx: float, my: float, mz: float,
        nx: float, ny: float, nz: float,
        position_gains: tuple[float, float, float, float, float, float],
        orientation_gains: tuple[float, float, float, float, float, float],
        dt: float,
    ) -> AdmittanceStatus:
        """:meth:`step_aligned` on floats: the servo loop's path (no array is read or written).

        The wrench error ``[f_e; mu_e]`` [N, Nm] and the normal ``n`` (non-zero; normalised
        here) are in the base frame; the constants of ``h`` and the gains are prepared once.
        """
        try:
            if not 0.0 < dt <= self.MAX_DT:
                self._status = AdmittanceStatus.BAD_DT
                return self._status
        except TypeError:
            self._status = AdmittanceStatus.BAD_DT
            return self._status
        h = float(dt)
        try:
            if not (h == self._prepared_h and position_gains is self._prepared_gains[0]
                    and orientation_gains is self._prepared_gains[1]):
                self._prepare(h, position_gains, orientation_gains)
            pkf, pdk, det_p, pqf, pdq, pisf, pdu = self._prepared_p
            okf, odk, det_o, oqf, odq, oisf, odu = self._prepared_o
            n2 = nx * nx + ny * ny + nz * nz
            x0x, x0y, x0z = self._xs
            v0x, v0y, v0z = self._vs
            # position: g = f - K x0 with K x = k_f x + (k_c - k_f)(n.x) n / |n|^2
            kd = pdk * (nx * x0x + ny * x0y + nz * x0z) / n2
            v1x, v1y, v1z, det_p = _aligned_rate(
                nx, ny, nz, n2, det_p, pqf, pdq, pisf, pdu, v0x, v0y, v0z,
                fx - (pkf * x0x + kd * nx), fy - (pkf * x0y + kd * ny),
                fz - (pkf * x0z + kd * nz), h,
            )
            ex, ey, ez, eta = self._qs  # orientation: y = Ko eps, g = mu - 2 (eta y + eps x y)
            w0x, w0y, w0z = self._ws
            kd = odk * (nx * ex + ny * ey + nz * ez) / n2
            yx, yy, yz = okf * ex + kd * nx, okf * ey + kd * ny, okf * ez + kd * nz
            w1x, w1y, w1z, det_o = _aligned_rate(
                nx, ny, nz, n2, det_o, oqf, odq, oisf, odu, w0x, w0y, w0z,
                mx - 2.0 * (eta * yx + ey * yz - ez * yy),
                my - 2.0 * (eta * yy + ez * yx - ex * yz),
                mz - 2.0 * (eta * yz + ex * yy - ey * yx), h,
            )
        except (TypeError, ValueError, ZeroDivisionError):
            raise ValueError(_ALIGNED_INPUT_ERROR) from None
        return self._commit(det_p, det_o, x0x, x0y, x0z, v0x, v0y, v0z, v1x, v1y, v1z,
                            ex, ey, ez, eta, w0x, w0y, w0z, w1x, w1y, w1z, h)

    def _prepare(self, h: float, position_gains: tuple, orientation_gains: tuple) -> None:
        """The step's constants for ``h`` [s] and the gains (:func:`_aligned_constants`).

        Kept until ``h`` or either gain tuple (by identity) changes: the loop's ``dt`` takes
        few distinct values (the controller's clock steps by one period) and the gains are the
        config's, so this runs a few times per run instead of every tick.
        """
        prepared_p = _aligned_constants(*position_gains, h)
        prepared_o = _aligned_constants(*orientation_gains, h)
        self._prepared_p, self._prepared_o = prepared_p, prepared_o
        self._prepared_h = h
        self._prepared_gains = (position_gains, orientation_gains)

    def _commit(self, det_p, det_o, x0x, x0y, x0z, v0x, v0y, v0z, v1x, v1y, v1z,
                ex, ey, ez, eta, w0x, w0y, w0z, w1x, w1y, w1z, h) -> AdmittanceStatus:
        """Validate a computed step, then write it into the state (or refuse it)."""
        if not (det_p - det_p == 0.0 and det_o - det_o == 0.0):  # NaN/inf in a matrix
            self._status = AdmittanceStatus.NON_FINITE
            return self._status
        if not (abs(det_p) > 1e-300 and abs(det_o) > 1e-300):
            self._status = AdmittanceStatus.SINGULAR
            return self._status
        check = v1x + v1y + v1z + w1x + w1y + w1z
        if check - check != 0.0:  # NaN or inf in the wrench or the state update
            self._status = AdmittanceStatus.NON_FINITE
            return self._status

        a = 0.5 * h
        self._xs = (x0x + a * (v0x + v1x), x0y + a * (v0y + v1y), x0z + a * (v0z + v1z))
        self._vs = (v1x, v1y, v1z)

        # q1 = Exp(h/2 (w0 + w1)) * q0, renormalised
        px, py, pz = a * (w0x + w1x), a * (w0y + w1y), a * (w0z + w1z)
        th = math.sqrt(px * px + py * py + pz * pz)
        if th < 1e-6:
            k = 0.5 - th * th / 48.0
            dw = 1.0 - th * th / 8.0
        else:
            k = math.sin(0.5 * th) / th
            dw = math.cos(0.5 * th)
        dx, dy, dz = k * px, k * py, k * pz
        qx = dw * ex + dx * eta + dy * ez - dz * ey
        qy = dw * ey - dx * ez + dy * eta + dz * ex
        qz = dw * ez + dx * ey - dy * ex + dz * eta
        qw = dw * eta - dx * ex - dy * ey - dz * ez
        inv = 1.0 / math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        self._qs = (qx * inv, qy * inv, qz * inv, qw * inv)
        self._ws = (w1x, w1y, w1z)
        self._status = _OK
        return _OK

    # --- output -----------------------------------------------------------------------------
    def compliant_pose(
        self,
        position_d_base: np.ndarray,
        R_d_base: np.ndarray,
        position_out: np.ndarray | None = None,
        R_out: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The compliant pose from the desired one: ``x_c = x_d + x_e``, ``R_c = R_e R_d``.

        Parameters
        ----------
        position_d_base : array-like, shape (3,)
            Desired TCP position [m], base frame.
        R_d_base : array-like, shape (3, 3)
            Desired TCP orientation (e.g. Algorithm 1's output), base frame.
        position_out : ndarray, shape (3,), optional
        R_out : ndarray, shape (3, 3), optional; must not alias ``R_d_base``.

        Returns
        -------
        (ndarray (3,), ndarray (3, 3))
            ``position_c_base`` [m] and ``R_c_base`` (the outs when given).
        """
        position_out = np.empty(3) if position_out is None else position_out
        R_out = np.empty((3, 3)) if R_out is None else R_out
        np.add(position_d_base, self._xs, out=position_out)
        np.matmul(matrix_from_quat_xyzw(self._qs), R_d_base, out=R_out)
        return position_out, R_out

    def compliant_pose_floats(
        self, px: float, py: float, pz: float, q_d_wxyz: tuple[float, float, float, float]
    ) -> tuple[float, float, float, tuple[float, float, float, float]]:
        """:meth:`compliant_pose` on floats: ``x_c = x_d + x_e`` [m] and ``q_c = q_e q_d``.

        Unit quaternions ``(w, x, y, z)``, scalar-first like :mod:`ur_surface.geometry`'s
        tuple helpers; base frame. Returns ``(x, y, z, q_c)``.
        """
        ex, ey, ez = self._xs
        x, y, z, w = self._qs
        return px + ex, py + ey, pz + ez, quat_wxyz_multiply((w, x, y, z), q_d_wxyz)
