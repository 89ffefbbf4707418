"""Integral adaptive law with sphere projection (IAL), the paper's eq. 4-5 (refs. [13], [14])."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from ur_surface.estimators.base import Estimator, symmetric_invariants

__all__ = ["IAL"]


class IAL(Estimator):
    """Integral adaptive law (eq. 4-5), the paper's IAL.

    ``n_dot = -gamma P(n) L n``, ``L_dot = -beta L + phi phi^T / (1 + |phi|^2)``,
    ``L(0) = 0``, ``phi`` = contact velocity.

    Parameters (Table I defaults): ``gamma`` = 1 [1/s] adaptation gain, ``beta`` = 0.8 [1/s]
    forgetting rate of the filter ``L``. The regressor is normalised by ``1 + |phi|^2`` with
    ``phi`` in m/s (so the normalised regressor is dimensionless and ``L`` is in seconds).

    Discretization of one update with sample ``phi_k`` held over ``dt`` (zero-order hold):

    1. filter first, exactly: ``L <- rho L + (1 - rho)/beta * phi phi^T / (1 + |phi|^2)``,
       ``rho = exp(-beta dt)`` (stable for every dt; equals Euler to first order);
    2. then the estimate, with the updated ``L``: one explicit Euler step of eq. 4 in the
       tangent space, ``t = -gamma dt P(n) L n``, mapped to the sphere by ``Exp_n(t)`` (instead
       of Euler + renormalisation; identical to first order, unit norm by construction).

    Rate: with a regressor that spans the tangent plane, the error decays at about
    ``gamma * lambda(L)``; on a circle at speed V, ``lambda(L) ~ V^2 / (2 beta (1 + V^2))``
    (0.015 s at 0.157 m/s: a time constant of about a minute with Table I's gamma). The Euler
    step is stable while ``gamma dt lambda_max(L) < 2``.

    Excitation: ``sqrt`` of the second invariant of ``L`` [s], about ``sqrt(l1 l2)`` of its two
    largest eigenvalues: 0 when the motion has been along a line only (the normal is not
    identifiable), grows with motion that spans the plane.

    After the motion stops: ``L`` decays as ``exp(-beta t)`` and keeps pulling the estimate
    towards its remembered least-excited direction; the estimate moves by at most
    :meth:`memory_bound` more (for a converged estimate on an unchanged surface, practically 0).
    """

    name: ClassVar[str] = "ial"
    DEFAULTS: ClassVar[dict[str, float]] = {"gamma": 1.0, "beta": 0.8}

    def __init__(self, initial_normal, **params: float) -> None:
        super().__init__(initial_normal, **params)
        self._gamma = self.params["gamma"]
        self._beta = self.params["beta"]
        self._last_dt = -1.0
        self._rho = self._gain = 0.0

    def _reset_state(self) -> None:
        self._l00 = self._l01 = self._l02 = self._l11 = self._l12 = self._l22 = 0.0

    def _advance(self, vx, vy, vz, speed_sq, dt):
        if dt != self._last_dt:
            self._last_dt = dt
            self._rho = math.exp(-self._beta * dt)
            self._gain = (1.0 - self._rho) / self._beta
        rho = self._rho
        w = self._gain / (1.0 + speed_sq)
        wx, wy, wz = w * vx, w * vy, w * vz
        l00 = self._l00 = rho * self._l00 + wx * vx
        l01 = self._l01 = rho * self._l01 + wx * vy
        l02 = self._l02 = rho * self._l02 + wx * vz
        l11 = self._l11 = rho * self._l11 + wy * vy
        l12 = self._l12 = rho * self._l12 + wy * vz
        l22 = self._l22 = rho * self._l22 + wz * vz
        nx, ny, nz = self._nx, self._ny, self._nz
        ux = l00 * nx + l01 * ny + l02 * nz
        uy = l01 * nx + l11 * ny + l12 * nz
        uz = l02 * nx + l12 * ny + l22 * nz
        s = ux * nx + uy * ny + uz * nz
        k = -self._gamma * dt
        return k * (ux - s * nx), k * (uy - s * ny), k * (uz - s * nz)

    def _excitation(self) -> float:
        return symmetric_invariants(
            self._l00, self._l01, self._l02, self._l11, self._l12, self._l22
        )[1]

    def memory_bound(self, dt: float) -> float:
        """``gamma dt ||L||_F rho / (1 - rho)`` [rad], ``rho = exp(-beta dt)``.

        Each zero-velocity update moves the estimate by ``|gamma dt P(n) L n| <= gamma dt
        ||L||`` while ``L`` shrinks by ``rho``; summing the geometric series gives this bound.
        """
        rho = math.exp(-self._beta * dt)
        fro = symmetric_invariants(
            self._l00, self._l01, self._l02, self._l11, self._l12, self._l22
        )[0]
        return self._gamma * dt * fro * rho / (1.0 - rho)

    @property
    def filter_matrix(self) -> np.ndarray:
        """The filter state ``L`` (3, 3) [s], a fresh array (not for the hot path)."""
        return np.array(
            [
                [self._l00, self._l01, self._l02],
                [self._l01, self._l11, self._l12],
                [self._l02, self._l12, self._l22],
            ]
        )
