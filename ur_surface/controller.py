"""The adaptive admittance controller of the paper's Fig. 2: estimator + Algorithms 1-2 + eq. 16.

Pure: no I/O, no clock, no driver. One tick is four named steps on preallocated arrays (the
servo loop calls them in this order; :meth:`AdaptiveAdmittanceController.step` composes them for
callers without a loop)::

    v_c  = ctrl.contact_velocity(tcp_pose_base, tcp_speed_base)      # eq. 2
    n    = ctrl.estimate(v_c, dt, excited, force_base)               # eq. 4-5 / 10-11 / 12-15
    ctrl.align(R_ref_base)                                           # Alg. 1 (-n_hat), Alg. 2
    code = ctrl.admit(p_d_base, wrench_ext_base, f_desired, dt, out) # eq. 16 + ref. [21]

Frames and signs (``docs/design.md``): everything in the robot's base frame; poses are UR poses
(6,) [m, rad rotvec] at the TCP; ``n_hat`` is the outward surface normal; the tool's z-axis is
aligned to ``-n_hat`` (Algorithm 1 is called with ``-n_hat``); the desired force the tool
applies is ``f_d = -f_desired n_hat`` [N]; ``wrench_ext_base`` (6,) is the wrench the
environment exerts on the tool (``robot.force_sign`` already applied).

Gains (Algorithm 2, re-aligned to ``n_hat`` every tick): ``X = x_free (I - n n^T) +
x_contact n n^T`` for ``X`` in ``Mp, Dp, Kp`` (position, Table II left) and ``Mo, Do, Ko``
(orientation, Table II right). The config guarantees ``M`` and ``D`` positive definite.

The estimator starts at ``-z_tool`` of the pose given to :meth:`reset` (the outward normal if the
tool points at the surface) and keeps that hemisphere. It is only updated on ticks the caller
marks as ``excited`` (the loop's :class:`ur_surface.safety.EstimatorGuard`); otherwise the last
estimate is held and the status says so.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from ur_surface.admittance import Admittance, AdmittanceStatus
from ur_surface.config.sections import ControllerConfig, EstimatorConfig
from ur_surface.estimators import Estimator, UpdateStatus, make_estimator
from ur_surface.feedforward import lead_point, tangent_plane_shift
from ur_surface.geometry import (
    align_gain_matrix,
    align_z_quat_wxyz,
    closest_rotvec,
    contact_point_velocity,
    matrix_from_quat_wxyz,
    matrix_from_rotvec,
    quat_wxyz_from_rotvec,
    rotvec_from_quat_wxyz,
)

__all__ = ["AdaptiveAdmittanceController", "ControllerStatus", "continuous_rotvec"]

# enum members as module constants (a module global is ~10 ns, ``Enum.MEMBER`` ~80 ns)
_ADMITTANCE_OK = AdmittanceStatus.OK
_UPDATE_OK = UpdateStatus.OK
_ZERO3 = (0.0, 0.0, 0.0)


class ControllerStatus(enum.IntEnum):
    """Outcome of one controller tick (logged in ``controller_status``)."""

    OK = 0  #: estimate updated, admittance stepped
    ESTIMATE_HELD = 1  #: not excited: the last estimate was kept (not a fault)
    ESTIMATE_REFUSED = 2  #: the estimator refused the sample (see its status); estimate kept
    ADMITTANCE_REFUSED = 3  #: the admittance refused the step (non-finite input): a fault

    @property
    def fault(self) -> bool:
        """True when the output pose must not be sent."""
        return self is ControllerStatus.ADMITTANCE_REFUSED


_OK = ControllerStatus.OK
_ESTIMATE_HELD = ControllerStatus.ESTIMATE_HELD
_ESTIMATE_REFUSED = ControllerStatus.ESTIMATE_REFUSED
_REFUSED = ControllerStatus.ADMITTANCE_REFUSED


def continuous_rotvec(rotvec: np.ndarray, previous: np.ndarray) -> None:
    """Replace ``rotvec`` (3,) in place by its equivalent closest to ``previous`` (3,).

    ``r`` and ``r - 2 pi r/|r|`` are the same rotation; near an angle of pi (a tool pointing
    down) the principal one flips sign between ticks, which a downstream Cartesian filter could
    take for a 2 pi turn. Allocation-free.
    """
    rx, ry, rz = float(rotvec[0]), float(rotvec[1]), float(rotvec[2])
    px, py, pz = float(previous[0]), float(previous[1]), float(previous[2])
    cx, cy, cz = closest_rotvec(rx, ry, rz, px, py, pz)
    if cx != rx or cy != ry or cz != rz:
        rotvec[0], rotvec[1], rotvec[2] = cx, cy, cz


class AdaptiveAdmittanceController:
    """Normal estimator + orientation/gain alignment + admittance, one step per tick.

    Parameters
    ----------
    controller : ControllerConfig
        Table II gains, the desired force, the contact offset ``e_r`` (eq. 2).
    estimator : EstimatorConfig
        Which estimator (by name) and its parameters (Table I).
    """

    def __init__(self, controller: ControllerConfig, estimator: EstimatorConfig) -> None:
        self.config = controller
        self.estimator: Estimator = make_estimator(
            estimator.name, initial_normal=np.array([0.0, 0.0, 1.0]), **estimator.params()
        )
        self.admittance = Admittance()
        pg, og = controller.position, controller.orientation
        #: Table II values per part, (m_free, m_contact, d_free, d_contact, k_free, k_contact)
        self._position_gains = (pg.m_free, pg.m_contact, pg.d_free, pg.d_contact,
                                pg.k_free, pg.k_contact)
        self._orientation_gains = (og.m_free, og.m_contact, og.d_free, og.d_contact,
                                   og.k_free, og.k_contact)
        self.contact_offset_tcp = np.asarray(controller.contact_offset_tcp, dtype=float)
        # e_r = 0 (the TCP is the contact point): eq. 2 does not need R_tcp (S(w) R 0 = 0 for
        # any finite R), so R_tcp_base is only computed when somebody reads it
        self._zero_offset = not np.any(self.contact_offset_tcp)
        self._R_tcp = np.eye(3)
        self._rotvec_tcp = (0.0, 0.0, 0.0)  # rotation vector of the last measured pose
        self._R_tcp_stale = False
        self._velocity_own = np.zeros(3)  # contact_velocity's default out
        self._velocity_out = self._velocity_own  # where the last contact_velocity wrote eq. 2
        #: desired orientation after Algorithm 1, unit quaternion (w, x, y, z), base frame
        self.q_d_wxyz = (1.0, 0.0, 0.0, 0.0)
        #: compliant orientation R_c = R_e R_d of the last :meth:`admit`, (w, x, y, z)
        self.q_c_wxyz = (1.0, 0.0, 0.0, 0.0)
        #: the desired pose of the last :meth:`admit`, x_d + rotvec(R_d) [m, rad], base frame,
        #: as six floats (the log's ``desired_pose_base``; :attr:`desired_pose_base` as an array)
        self.desired_pose_floats = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self._last_rotvec_c = (0.0, 0.0, 0.0)  # continuity references (floats)
        self._last_rotvec_d = (0.0, 0.0, 0.0)
        self.status = ControllerStatus.OK

    # --- set-up (not per tick) --------------------------------------------------------------
    @property
    def R_tcp_base(self) -> np.ndarray:  # noqa: N802 (the project's frame naming)
        """Measured TCP orientation (3, 3) of the last :meth:`contact_velocity`, base frame."""
        if self._R_tcp_stale:
            matrix_from_rotvec(self._rotvec_tcp, out=self._R_tcp)
            self._R_tcp_stale = False
        return self._R_tcp

    @property
    def R_d_base(self) -> np.ndarray:  # noqa: N802 (the project's frame naming)
        """Desired orientation (3, 3) after the last :meth:`align` (Algorithm 1), base frame.

        A new array; the tick keeps it as the quaternion :attr:`q_d_wxyz`.
        """
        return matrix_from_quat_wxyz(self.q_d_wxyz)

    @property
    def normal(self) -> np.ndarray:
        """Current outward normal estimate ``n_hat`` (3,), base frame (read-only view)."""
        return self.estimator.normal

    @property
    def contact_velocity_base(self) -> np.ndarray:
        """Eq. 2's contact-point velocity (3,) [m/s] of the last :meth:`contact_velocity`.

        Base frame; a copy of what that call wrote into its ``out`` (a new array).
        """
        return np.array(self._velocity_out)

    @property
    def desired_pose_base(self) -> np.ndarray:
        """Desired pose (6,) of the last :meth:`admit` (or :meth:`reset`), x_d + rotvec(R_d).

        [m, rad], base frame; a new array (the tick keeps :attr:`desired_pose_floats`).
        """
        return np.array(self.desired_pose_floats)

    def reset(
        self,
        tcp_pose_base: np.ndarray,
        position_d_base: np.ndarray | None = None,
        R_ref_base: np.ndarray | None = None,
        initial_normal: np.ndarray | None = None,
    ) -> None:
        """Start from the measured pose (bumpless): the compliant pose equals ``tcp_pose_base``.

        The estimate restarts at ``initial_normal`` (default ``-z_tool`` of ``tcp_pose_base``);
        the desired position defaults to the measured one and the reference orientation of
        Algorithm 1 to the measured one.
        """
        pose = np.asarray(tcp_pose_base, dtype=float)
        R_act = matrix_from_rotvec(pose[3:6])
        n0 = -R_act[:, 2] if initial_normal is None else np.asarray(initial_normal, dtype=float)
        self.estimator.reset(n0)
        R_ref = R_act if R_ref_base is None else np.asarray(R_ref_base, dtype=float)
        self.align(R_ref)
        p_d = pose[:3] if position_d_base is None else np.asarray(position_d_base, dtype=float)
        self.admittance.reset(x_e=pose[:3] - p_d, R_e=R_act @ self.R_d_base.T)
        self._last_rotvec_c = self._last_rotvec_d = tuple(float(v) for v in pose[3:6])
        self.q_c_wxyz = quat_wxyz_from_rotvec(*self._last_rotvec_c)
        self.desired_pose_floats = (*(float(v) for v in p_d), *self._last_rotvec_d)
        self.status = ControllerStatus.OK

    # --- the named steps of one tick --------------------------------------------------------
    def contact_velocity(
        self, tcp_pose_base: np.ndarray, tcp_speed_base: np.ndarray,
        out: np.ndarray | memoryview | None = None,
    ) -> np.ndarray | memoryview:
        """Eq. 2: ``p_c_dot = p_e_dot + S(w) R_e e_r`` (3,) [m/s], base frame.

        Written into ``out`` (default: a buffer owned here; a float64 array or a writable
        memoryview of one, whose element stores are cheaper) and returned;
        :attr:`contact_velocity_base` reads it back.
        """
        out = self._velocity_out = self._velocity_own if out is None else out
        if self._zero_offset:
            p, t = tcp_pose_base, tcp_speed_base
            _, _, _, rx, ry, rz = p.tolist() if type(p) is np.ndarray else [float(c) for c in p]
            vx, vy, vz, wx, wy, wz = t.tolist() if type(t) is np.ndarray else [
                float(c) for c in t]
            self._rotvec_tcp = (rx, ry, rz)
            self._R_tcp_stale = True
            if math.isfinite(rx + ry + rz + wx + wy + wz):
                # e_r = 0: S(w) R e_r = 0 exactly for any finite R and w
                out[0], out[1], out[2] = vx, vy, vz
            else:  # the full eq. 2, so that a non-finite pose or twist gives NaN as it does
                contact_point_velocity(t, self.R_tcp_base, self.contact_offset_tcp, out=out)
        else:
            R = matrix_from_rotvec(tcp_pose_base[3:6], out=self._R_tcp)
            self._R_tcp_stale = False
            contact_point_velocity(tcp_speed_base, R, self.contact_offset_tcp, out=out)
        return out

    def estimate(
        self,
        contact_velocity_base: np.ndarray,
        dt: float,
        excited: bool,
        force_base: np.ndarray | None = None,
    ) -> np.ndarray:
        """Update the normal estimate with one sample when ``excited``; returns ``n_hat``.

        ``force_base`` (3,) [N]: the contact force on the tool, base axes (the force part of
        ``wrench_ext_base``); used by estimators with ``uses_force`` (``fusion``), ignored by
        the others.
        """
        if not excited:
            self.status = _ESTIMATE_HELD
            return self.estimator.normal
        n_hat = self.estimator.update(contact_velocity_base, dt, force_base)
        refused = self.estimator.status is not _UPDATE_OK
        self.status = _ESTIMATE_REFUSED if refused else _OK
        return n_hat

    def align(self, R_ref_base: np.ndarray | tuple) -> None:
        """Algorithm 1 (tool z to ``-n_hat``, closest to ``R_ref_base``) and Algorithm 2 (gains).

        ``R_ref_base`` (3, 3), base frame: an array, or its rows as three tuples of floats (the
        paths' ``sample_floats``).
        """
        nx, ny, nz = self.estimator.normal_xyz
        self.q_d_wxyz = align_z_quat_wxyz(-nx, -ny, -nz, R_ref_base)
        # Algorithm 2 is applied inside the admittance step in closed form (step_aligned): the
        # matrices are never built per tick; :attr:`gains` builds them for whoever reads them

    @property
    def gains(self) -> tuple[np.ndarray, ...]:
        """Aligned gain matrices (3, 3) ``Mp, Dp, Kp, Mo, Do, Ko`` for the current ``n_hat``.

        Algorithm 2: ``X = x_free (I - n n^T) + x_contact n n^T``, base frame. Built when
        read; the tick uses the same gains through :meth:`Admittance.step_aligned`.
        """
        n = self.estimator.normal
        g = (*self._position_gains, *self._orientation_gains)
        return tuple(align_gain_matrix(n, g[i], g[i + 1]) for i in range(0, 12, 2))

    def lead_reference(
        self,
        position_d_base: np.ndarray,
        velocity_d_base: np.ndarray,
        acceleration_d_base: np.ndarray,
        lead: float,
        plane_normal_base: np.ndarray,
        tangent_plane: bool,
        out: np.ndarray,
    ) -> np.ndarray:
        """Feed-forward reference position (3,) [m] for :meth:`admit`'s ``position_ref_base``.

        ``x_ref = x_d + P_m (lead x_d' + lead^2/4 x_d'') [+ s]`` (:mod:`ur_surface.feedforward`):
        the inverse of the servo lag in the path plane (unit normal ``plane_normal_base``
        (3,)); with ``tangent_plane`` also ``s``, the tangential move onto the estimated tangent
        plane at the compliant point. Call after :meth:`estimate` (uses ``n_hat``) and before
        :meth:`admit` (uses the admittance offset ``x_e`` of the last tick).
        """
        out[0], out[1], out[2] = self.lead_reference_floats(
            position_d_base.tolist(), velocity_d_base.tolist(), acceleration_d_base.tolist(),
            lead, plane_normal_base.tolist(), tangent_plane)
        return out

    def lead_reference_floats(
        self, position_d_base, velocity_d_base, acceleration_d_base, lead: float,
        plane_normal_base, tangent_plane: bool,
    ) -> tuple[float, float, float]:
        """:meth:`lead_reference` on float triples (x, y, z): returns ``x_ref`` [m], base."""
        shift = _ZERO3
        if tangent_plane:
            shift = tangent_plane_shift(
                self.admittance._xs, self.estimator.normal_xyz, plane_normal_base)
        return lead_point(position_d_base, velocity_d_base, acceleration_d_base, lead,
                          plane_normal_base, shift)

    def admit(
        self,
        position_d_base: np.ndarray | tuple[float, float, float],
        wrench_ext_base: np.ndarray,
        f_desired: float,
        dt: float,
        out: np.ndarray | memoryview,
        position_ref_base: np.ndarray | tuple[float, float, float] | None = None,
    ) -> ControllerStatus:
        """Eq. 16 (position) and ref. [21] (orientation): write the compliant pose into ``out``.

        ``position_d_base`` (3,) desired position [m] (an array or three floats); the desired
        orientation is the last :meth:`align`'s ``R_d``; ``f_desired`` [N] the force magnitude
        to apply along ``-n_hat`` (the loop lowers it while backing off); ``out`` (6,) [m, rad
        rotvec], a float64 array or a writable memoryview of one (the loop's: its element
        stores are cheaper). ``position_ref_base`` (3,) [m], array or floats: the reference the
        compliant offset is added to (:meth:`lead_reference`; default ``position_d_base``); the
        log keeps ``x_d`` (:attr:`desired_pose_floats`). Returns ``ADMITTANCE_REFUSED``
        (``out`` untouched) when the step is refused.
        """
        nx, ny, nz = self.estimator.normal_xyz
        fx, fy, fz, mx, my, mz = wrench_ext_base.tolist()
        adm = self.admittance
        # eq. 16's input [f_e; mu_e] (admittance.wrench_error): f_e = f_d + wrench_ext[:3] with
        # f_d = -f_desired n_hat, mu_e = wrench_ext[3:]; gains aligned by Algorithm 2
        status = adm.step_aligned_floats(
            fx - f_desired * nx, fy - f_desired * ny, fz - f_desired * nz, mx, my, mz,
            nx, ny, nz, self._position_gains, self._orientation_gains, dt,
        )
        if status is not _ADMITTANCE_OK:
            self.status = _REFUSED
            return _REFUSED
        p = position_d_base
        px, py, pz = p if type(p) is tuple else p.tolist()
        ref = position_ref_base
        if ref is None:
            ref = px, py, pz
        elif type(ref) is not tuple:
            ref = ref.tolist()
        q_d = self.q_d_wxyz
        cx, cy, cz, q_c = adm.compliant_pose_floats(*ref, q_d)
        self.q_c_wxyz = q_c
        rx, ry, rz = self._last_rotvec_c = rotvec_from_quat_wxyz(q_c, *self._last_rotvec_c)
        out[0], out[1], out[2], out[3], out[4], out[5] = cx, cy, cz, rx, ry, rz
        rx, ry, rz = self._last_rotvec_d = rotvec_from_quat_wxyz(q_d, *self._last_rotvec_d)
        self.desired_pose_floats = (px, py, pz, rx, ry, rz)
        return self.status

    def step(
        self,
        tcp_pose_base: np.ndarray,
        tcp_speed_base: np.ndarray,
        wrench_ext_base: np.ndarray,
        position_d_base: np.ndarray,
        R_ref_base: np.ndarray,
        f_desired: float,
        dt: float,
        out: np.ndarray,
        excited: bool = True,
    ) -> ControllerStatus:
        """One whole tick (the four named steps); writes the compliant pose (6,) into ``out``.

        Returns the :class:`ControllerStatus` (``ADMITTANCE_REFUSED``: do not send ``out``).
        """
        v = self.contact_velocity(tcp_pose_base, tcp_speed_base)
        self.estimate(v, dt, excited, wrench_ext_base[:3])
        self.align(R_ref_base)
        return self.admit(position_d_base, wrench_ext_base, f_desired, dt, out)
