"""Force limits: the soft limit backs off, the hard one stops the arm.

:class:`ForceMonitor` checks the contact force against both; :class:`ForceBackoff` lowers
the desired force while the soft limit is exceeded.
"""

from __future__ import annotations

import math

import numpy as np

from ur_surface.faults import FaultCode
from ur_surface.safety.limits import LimitsConfig

__all__ = ["ForceBackoff", "ForceMonitor"]

_NONE = FaultCode.NONE  # a module global: ``FaultCode.NONE`` costs ~80 ns per look-up


class ForceMonitor:
    """Soft and hard limits on the contact force magnitude ``|wrench_ext_base[:3]|`` [N].

    ``check`` returns ``(FORCE_HARD_LIMIT, True)`` at or above ``force_hard`` (stop the arm) and
    ``(NONE, True)`` above ``force_soft`` (back off, see :class:`ForceBackoff`), else
    ``(NONE, False)``. The magnitude, not the normal component, is limited: a wrong normal
    estimate must not hide a large force. A non-finite wrench is reported as
    ``NONFINITE_FORCE`` (the :class:`SampleGuard` runs first, so this means a bug upstream).
    ``n_hat`` (3,) outward unit normal, base frame, is used for the normal component kept in
    :attr:`normal_force` (for the log/status line).
    """

    def __init__(self, limits: LimitsConfig) -> None:
        self._soft = limits.force_soft
        self._hard = limits.force_hard
        self.force_norm = 0.0  #: ``|f_ext|`` of the last check [N]
        self.normal_force = 0.0  #: f_ext . n_hat of the last check [N] (> 0 pressing)

    def check(
        self, wrench_ext_base: np.ndarray, n_hat: np.ndarray | tuple[float, float, float]
    ) -> tuple[FaultCode, bool]:
        """``wrench_ext_base`` (6,) [N, Nm] exerted by the environment on the tool, base axes.

        ``n_hat`` (3,): an array or three floats (the estimator's ``normal_xyz``).
        """
        fx, fy, fz, _, _, _ = wrench_ext_base.tolist()
        nx, ny, nz = n_hat if type(n_hat) is tuple else n_hat.tolist()
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        self.force_norm = norm
        self.normal_force = fx * nx + fy * ny + fz * nz
        if not math.isfinite(norm):
            return FaultCode.NONFINITE_FORCE, False
        if norm >= self._hard:
            return FaultCode.FORCE_HARD_LIMIT, True
        return _NONE, norm > self._soft


class ForceBackoff:
    """How the loop backs off at the soft force limit: it lowers the desired force.

    While the soft flag is set, the desired force magnitude the controller is given ramps down
    at ``backoff_rate`` [N/s] towards ``backoff_min_fraction * f_desired``; once the force is
    below ``force_soft`` again it ramps back up to ``f_desired`` at the same rate.

    Why the desired force and not a position offset along ``n_hat``: with Table II's
    ``k_p,contact = 0`` the admittance (eq. 16) is a pure damper along the normal, so an offset
    added to the target would be integrated away; lowering ``f_d`` makes the admittance itself
    retreat along the estimated normal (``f_e = f_d + wrench_ext`` turns outward) and keeps the
    motion smooth (the :class:`CommandLimiter` still clamps it).
    """

    def __init__(self, limits: LimitsConfig, period: float) -> None:
        self._step = limits.backoff_rate * period
        self._min_fraction = limits.backoff_min_fraction
        self._value: float | None = None
        #: True while the desired force is below the configured one (read-only; a plain
        #: attribute, set by :meth:`update`: the log reads it every tick)
        self.active = False

    def reset(self) -> None:
        """Back to the configured desired force (a new contact)."""
        self._value = None
        self.active = False

    def update(self, soft: bool, f_desired: float) -> float:
        """Return the desired force magnitude [N] to use this tick."""
        v = f_desired if self._value is None else self._value
        if soft:
            v = max(self._min_fraction * f_desired, v - self._step)
        else:
            v = min(f_desired, v + self._step)
        self._value = None if v >= f_desired else v
        self.active = self._value is not None
        return v
