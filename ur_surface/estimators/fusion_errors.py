"""The force errors ``fusion`` removes: a bias, a payload error, the compliance, inertia, friction.

The learning steps of :class:`ur_surface.estimators.fusion.Fusion` (equations and rates in its
docstring), kept apart from the fusion itself. Pure maths on the estimator's state.
"""

from __future__ import annotations

import math

__all__ = ["ForceErrorLearning", "G"]

_ACCEL_TAU = 0.02  #: [s] low-pass of the finite-difference acceleration (inertia compensation)
_MU_MAX = 2.0  #: [-] the learned friction coefficient stays in [0, _MU_MAX]
_BIAS_CLIP = 0.15  #: [rad] the bias learns from the disagreement clipped to +-0.15 rad
_BIAS_FORCE = 0.6  #: [-] ... and only above this fraction of the low-passed normal force
_FDOT_TAU = 0.1  #: [s] the normal force's rate is low-passed at this (compliance)
_KAPPA_MAX = 0.01  #: [m/N] the learned contact compliance stays in [0, _KAPPA_MAX]
_KAPPA_SPEED_SQ = 0.05 ** 2  #: [m^2/s^2] the compliance is learned only sliding faster
G = 9.81  #: [m/s^2] gravity, along -z of the base frame (payload leak)


class ForceErrorLearning:
    """Mixin of :class:`~ur_surface.estimators.fusion.Fusion`: the force error learning steps.

    Reads and writes the estimator's state (``_bx``, ``_by``, ``_bz`` [N], ``_dm`` [kg],
    ``_kappa`` [m/N], ...); see ``Fusion`` for the equations.
    """

    def _learn_bias(self, d, fn, tx, ty, tz, vt_sq, den, c, dt) -> None:
        """LMS of the force bias ``b`` on the along-slip disagreement ``f_n d = b . u``."""
        if fn < _BIAS_FORCE * self._fn_lp:
            return
        if self._kk:
            d = self._learn_compliance(d, den, c, vt_sq, dt)
        if d > _BIAS_CLIP:  # Huber: an outlier (a bounce) pulls no harder than this
            d = _BIAS_CLIP
        elif d < -_BIAS_CLIP:
            d = -_BIAS_CLIP
        # on a fixed part: the low-passed normal force, so that a constant disagreement (the
        # friction coefficient's error) does not follow a normal force that rings with the path
        f = self._fn_lp if self._kk else fn
        k = dt * self._kb * c * vt_sq / (vt_sq + self._vb_sq) * f * d / math.sqrt(den)
        self._bx += k * tx
        self._by += k * ty
        self._bz += k * tz
        if self._kp:
            lx, ly, lz = self._L
            self._dm += self._kp * k * (tx * lx + ty * ly + tz * lz)

    def _rate_fn(self, fn, dt) -> None:
        """The normal force's rate [N/s]: a dirty derivative, ``s / (tau s + 1)``."""
        if not self._fn_f:
            self._fn_f = fn
        a = dt / (_FDOT_TAU + dt)
        fdot = (fn - self._fn_f) / (_FDOT_TAU + dt)
        self._fn_f += a * (fn - self._fn_f)
        self._fdot = fdot

    def _learn_compliance(self, d, den, c, vt_sq, dt):
        """Remove ``-kappa f_n' / |v_t|`` from ``d`` and learn ``kappa`` [m/N] by NLMS."""
        h = -self._fdot / math.sqrt(den)
        dc = d - self._kappa * h
        if vt_sq < _KAPPA_SPEED_SQ:  # slow: h is large and noisy, d too; not learned from
            return dc
        a = dt * self._inv_tau
        self._h_sq += (a if a < 1.0 else 1.0) * (h * h - self._h_sq)
        k = self._kappa + dt * self._kk * c * dc * h / (self._h_sq + 1e-9)
        self._kappa = 0.0 if k < 0.0 else (_KAPPA_MAX if k > _KAPPA_MAX else k)
        return dc

    def _payload_bias(self):
        """The force bias ``b + dm L`` [N]; stores ``L = g - Q g`` [N/kg] (``Q``: n0 to n)."""
        ox, oy, oz = self._n0
        nx, ny, nz = self._nx, self._ny, self._nz
        ax, ay, az = oy * nz - oz * ny, oz * nx - ox * nz, ox * ny - oy * nx  # n0 x n
        c = ox * nx + oy * ny + oz * nz  # > 0: the estimate stays in n0's hemisphere
        h = -G * az / (1.0 + c)  # Q g = c g + a x g + a (a . g) / (1 + c), g = (0, 0, -G)
        lx, ly, lz = self._L = (G * ay - ax * h, -G * ax - ay * h, G * c - G - az * h)
        dm = self._dm
        return self._bx + dm * lx, self._by + dm * ly, self._bz + dm * lz

    def _accelerate(self, vx, vy, vz, dt) -> None:
        """Low-passed finite-difference acceleration of the contact point [m/s^2]."""
        prev = self._v_prev
        self._v_prev = (vx, vy, vz)
        if prev is None:
            return
        a = dt / (_ACCEL_TAU + dt)
        inv = a / dt
        self._ax += inv * (vx - prev[0]) - a * self._ax
        self._ay += inv * (vy - prev[1]) - a * self._ay
        self._az += inv * (vz - prev[2]) - a * self._az

    def _learn_friction(self, vx, vy, vz, speed_sq, fx, fy, fz, fn, c, dt) -> None:
        """LMS on the friction ratio along the measured velocity (static surfaces only)."""
        y = -(fx * vx + fy * vy + fz * vz) / (fn * math.sqrt(speed_sq))
        g = speed_sq / (speed_sq + self._g_sq)
        mu = self._mu + dt * self._rate * c * g * (y - self._mu)
        self._mu = 0.0 if mu < 0.0 else (_MU_MAX if mu > _MU_MAX else mu)
