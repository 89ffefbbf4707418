"""Riemannian gradient descent on S^2 (RGD), the paper's eq. 7-11."""

from __future__ import annotations

from typing import ClassVar

from ur_surface.estimators.base import Estimator

__all__ = ["RGD"]


class RGD(Estimator):
    """Riemannian gradient descent (eq. 10): ``n <- Exp_n(-gamma T_s grad f(n))``.

    The cost is ``f(n) = 1/2 (n^T v)^2`` (eq. 7), its Euclidean gradient ``(n^T v) v`` (eq. 8)
    and its Riemannian gradient ``(n^T v) (v - (n^T v) n)`` (eq. 11), ``v`` the contact-point
    velocity.

    Parameter (Table I default): ``gamma`` = 250 [s/m^2].

    Discretization: exactly eq. 10 as printed, one explicit Euler step per sample in the tangent
    space mapped by the exponential map; ``T_s`` is the measured ``dt`` of the sample, and the
    sample is used in the same update (no delay). There is no filter state.

    Rate: the step per update is ``gamma dt |v|^2 sin(a) cos(a)`` for an error angle ``a`` in
    the plane of ``v``; on a circle at speed V the error decays at about ``gamma V^2 / 2`` [1/s]
    (3.1/s at 0.157 m/s with Table I), so the rate scales with the square of the path speed
    (see ``rgd-n`` for a speed-normalised variant). That holds while the rate is well below the
    rate at which the direction of motion turns (``V / r`` on a circle of radius r): one sample
    only constrains the error component along ``v``, so the component across it is corrected
    only as the path turns, and a faster gain gains little beyond that. The step is stable while
    ``gamma dt |v|^2 < 2``.

    Excitation: ``|v|^2`` of the last accepted sample [m^2/s^2].

    After the motion stops: nothing moves (no memory; :meth:`memory_bound` is 0).
    """

    name: ClassVar[str] = "rgd"
    DEFAULTS: ClassVar[dict[str, float]] = {"gamma": 250.0}

    def __init__(self, initial_normal, **params: float) -> None:
        super().__init__(initial_normal, **params)
        self._gamma = self.params["gamma"]

    def _reset_state(self) -> None:
        self._speed_sq = 0.0

    def _advance(self, vx, vy, vz, speed_sq, dt):
        self._speed_sq = speed_sq
        nx, ny, nz = self._nx, self._ny, self._nz
        s = nx * vx + ny * vy + nz * vz
        k = -self._gamma * dt * s
        return k * (vx - s * nx), k * (vy - s * ny), k * (vz - s * nz)

    def _excitation(self) -> float:
        return self._speed_sq
