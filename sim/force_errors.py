"""The force errors of a real cell between the contact and ``actual_TCP_force`` (beyond noise).

:class:`ForceErrors` turns the true contact wrench at the TCP (base axes, the environment's
wrench on the tool) into what the F/T sensor path reports before white noise and the constant
bias (:class:`ur_surface_sim.contact.FtSensor` adds those). Each error is off at zero:

- **bias drift** ``bias_drift`` [N/s]: the e-series sensor is relative and drifts (with
  temperature) after ``zeroFtSensor``; modelled as a force bias growing linearly since the last
  zeroing, ``b = bias_drift (t - t_zero) R d``, along a fixed direction ``d`` of the sensor
  frame drawn from the seed (``R``: sensor = flange orientation in the base);
- **payload error** ``payload_mass_error`` [kg] (actual minus configured mass) and
  ``payload_cog_error`` [m] (3,) (actual minus configured centre of gravity, flange frame):
  the controller removes the configured payload's gravity, the rest stays in the reading. The
  sensor is zeroed in its own frame, so what remains after zeroing at orientation ``R0`` is
  ``(I - R R0^T) dm g`` in base axes: zero at the zeroing pose, ``dm g sin(tilt)`` as the tool
  tilts away from it; the torque part is ``R (dc x m g_s)`` minus its value at ``R0``
  (``g_s = R^T g``, ``m`` = ``tool_mass``, or ``dm`` when that is 0; the mass error's own
  moment is not modelled);
- **F/T low-pass** ``filter_time_constant`` [s]: a first-order lag of the reading (exact
  discretisation, ``a = 1 - exp(-dt / tau)``; applied to the wrench and the inertial force, the
  slow drift and payload terms are added after it); 0: none;
- **tool inertia** ``tool_mass`` [kg]: the mass beyond the sensor; gravity compensation does
  not remove its inertial force, so the reading is ``f_ext - m a`` with ``a`` the TCP's linear
  acceleration (backward difference of ``actual_TCP_speed``); rotational inertia not modelled.

Gravity is ``-9.81 m/s^2`` along the base z axis (an upright robot base).
Deterministic: the only random draw is the drift direction (from the given generator).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["GRAVITY", "ForceErrors"]

GRAVITY = 9.81  #: [m/s^2]


class ForceErrors:
    """Force errors of the sensing path (module docstring); ``apply`` once per world step.

    Parameters
    ----------
    bias_drift : float
        Drift rate of the force bias after zeroing [N/s] (>= 0).
    payload_mass_error : float
        Actual minus configured payload mass [kg].
    payload_cog_error : sequence of 3 floats
        Actual minus configured centre of gravity, flange frame [m].
    filter_time_constant : float
        First-order low-pass time constant of the reading [s] (>= 0; 0: no filter).
    tool_mass : float
        Mass of the tool beyond the sensor [kg] (>= 0): inertial force ``-m a``.
    rng : numpy.random.Generator, optional
        Draws the drift direction (uniform on the sphere); default: a fixed generator.
    """

    def __init__(
        self,
        bias_drift: float = 0.0,
        payload_mass_error: float = 0.0,
        payload_cog_error=(0.0, 0.0, 0.0),
        filter_time_constant: float = 0.0,
        tool_mass: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> None:
        rng = np.random.default_rng(0) if rng is None else rng
        d = rng.standard_normal(3)
        self.drift_direction_sensor = d / np.linalg.norm(d)  #: (3,) unit, sensor frame
        self.bias_drift = float(bias_drift)
        self.dm = float(payload_mass_error)
        self.dc = np.asarray(payload_cog_error, dtype=float).reshape(3)
        self._dc = tuple(self.dc.tolist())
        self.tau = float(filter_time_constant)
        self.tool_mass = float(tool_mass)
        self.enabled = bool(
            self.bias_drift or self.dm or np.any(self.dc) or self.tau or self.tool_mass
        )
        self._payload = bool(self.dm or np.any(self.dc))
        self.out = np.zeros(6)  #: last output (6,) base axes [N, Nm]
        self._R0 = None  # sensor orientation at the last zeroing
        self._leak0 = np.zeros(6)  # payload residual (sensor frame) at the zeroing pose
        self._t_zero = 0.0
        self._t = 0.0
        self._v_prev: np.ndarray | None = None
        self._filtered: np.ndarray | None = None
        self._a_dt = -1.0
        self._a = 1.0
        self._buf = np.zeros(6)
        #: (6,) the part of :attr:`out` that is relative to the last zeroing (payload leak and
        #: drift since then): zero right after :meth:`zero`; the sensor's own zero offset must
        #: not absorb it again
        self.since_zero = np.zeros(6)

    @classmethod
    def from_params(cls, ft, rng: np.random.Generator | None = None) -> ForceErrors:
        """Build from an object with the ``sim.ft`` fields (missing ones: off)."""
        return cls(
            bias_drift=getattr(ft, "bias_drift", 0.0),
            payload_mass_error=getattr(ft, "payload_mass_error", 0.0),
            payload_cog_error=getattr(ft, "payload_cog_error", (0.0, 0.0, 0.0)),
            filter_time_constant=getattr(ft, "filter_time_constant", 0.0),
            tool_mass=getattr(ft, "tool_mass", 0.0),
            rng=rng,
        )

    def _payload_residual_sensor(self, R: np.ndarray, out: np.ndarray) -> None:
        """Payload gravity the compensation misses, sensor frame (6,).

        Gravity in the sensor frame is ``R.T @ (0, 0, -g)``, the third row of ``R`` times -g;
        the torque ``dc x (m g_s)``, written out on floats (``np.cross`` costs tens of us on
        a 3-vector; the same products and differences, so the same bits).
        """
        gx, gy, gz = (R[2] * -GRAVITY).tolist()
        dm, m = self.dm, self.tool_mass or self.dm
        cx, cy, cz = self._dc
        fx, fy, fz = m * gx, m * gy, m * gz
        out[...] = (dm * gx, dm * gy, dm * gz,
                    cy * fz - cz * fy, cz * fx - cx * fz, cx * fy - cy * fx)

    def zero(self, R_sensor_base: np.ndarray) -> None:
        """The sensor was zeroed now, at orientation ``R_sensor_base`` (3, 3)."""
        self._R0 = np.array(R_sensor_base, dtype=float)
        self._t_zero = self._t
        if self._payload:
            self._payload_residual_sensor(self._R0, self._leak0)

    def apply(
        self,
        wrench_true_base: np.ndarray,
        dt: float,
        R_sensor_base: np.ndarray,
        tcp_speed_base: np.ndarray,
    ) -> np.ndarray:
        """The wrench (6,) [N, Nm] base axes the sensor path reports (before noise and bias).

        ``dt`` [s] since the last call, ``R_sensor_base`` (3, 3) the sensor (flange) orientation,
        ``tcp_speed_base`` (6,) the TCP twist [m/s, rad/s]. Returns :attr:`out` (reused).
        """
        out = self.out
        out[:] = wrench_true_base
        if not self.enabled:
            return out
        self._t += dt
        if self._R0 is None:
            self.zero(R_sensor_base)
        R = np.asarray(R_sensor_base, dtype=float)
        if self.tool_mass:
            v = tcp_speed_base[:3]
            if self._v_prev is None:
                self._v_prev = np.array(v, dtype=float)
            elif dt > 0.0:
                out[:3] -= self.tool_mass * (v - self._v_prev) / dt
                self._v_prev[:] = v
        if self.tau > 0.0 and dt > 0.0:
            if self._filtered is None:
                self._filtered = out.copy()
            else:
                if dt != self._a_dt:
                    self._a_dt, self._a = dt, 1.0 - math.exp(-dt / self.tau)
                self._filtered += self._a * (out - self._filtered)
                out[:] = self._filtered
        z = self.since_zero
        z.fill(0.0)
        if self._payload:
            buf = self._buf
            self._payload_residual_sensor(R, buf)
            buf -= self._leak0  # zeroed in the sensor frame
            z[:3] = R @ buf[:3]
            z[3:] = R @ buf[3:]
        if self.bias_drift:
            z[:3] += (self.bias_drift * (self._t - self._t_zero)) * (
                R @ self.drift_direction_sensor
            )
        out += z
        return out
