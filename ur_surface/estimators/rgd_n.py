"""Speed-normalised Riemannian gradient descent (``rgd-n``).

RGD whose rate does not scale with the square of the path speed. Not in the paper; added
because it clearly beats ``rgd`` when the path speed is not the one the gain was tuned for.
"""

from __future__ import annotations

from typing import ClassVar

from ur_surface.estimators.base import Estimator

__all__ = ["NormalizedRGD"]


class NormalizedRGD(Estimator):
    """RGD (eq. 7-11) with the step normalised by the regressor energy (normalised LMS on S^2).

    ``n <- Exp_n(-gamma dt grad f(n) / (|v|^2 + v_min^2))``,
    ``grad f(n) = (n^T v) (v - (n^T v) n)`` (eq. 11 applied to eq. 8).

    Why: the paper's RGD adapts at ``gamma V^2 / 2`` on a circle at speed V, so Table I's gain
    (tuned for one speed) is 100 times slower at a tenth of the speed; the paper's printed
    0.05 Hz circle (16 mm/s) gives a time constant of about 30 s. Dividing by ``|v|^2`` makes the
    step depend only on the direction of motion: the error decays at about ``gamma / 2`` [1/s]
    at every speed well above ``v_min`` (within the limit below), and the step per update is
    bounded by ``gamma dt / 2`` whatever the speed (stable for ``gamma dt < 2``, no overshoot
    at high speed). ``v_min`` keeps it quiet when the tool barely moves (the update then fades
    out as ``|v|^2 / v_min^2``, so velocity noise at standstill is not amplified).

    Parameters (defaults): ``gamma`` = 10 [1/s], ``v_min`` = 0.005 [m/s].

    Limit (as for ``rgd``): one sample only constrains the error component along ``v``; the
    component across it is corrected as the path turns, at the turning rate ``V / r`` of a
    circle. While ``gamma / 2`` is below that rate the error decays at about ``gamma / 2``;
    above it the estimate stays orthogonal to ``v`` and is carried along as ``v`` turns, and
    the cross-track error decays at roughly ``(V / r)^2 / gamma``: a larger gain is then
    *slower*. ``tools/converge.py`` (30 deg off, time to 1 deg, error along / across the first
    velocity): 2.4 / 3.4 s on the 0.5 Hz circle (3.1 rad/s), 13 / 325 s on the paper's 0.05 Hz
    path (0.31 rad/s), where ``gamma`` ~ 0.5-1 is faster (15-30 s). The default suits the
    0.5 Hz circle and the paper's moving plate (tracking needs ``gamma`` >~ 8 there); on a
    slowly turning path lower it.

    Discretization: as ``rgd``: one explicit Euler step per sample in the tangent space mapped
    by the exponential map, using the sample in the same update; no filter state.

    Excitation: ``|v|^2`` of the last accepted sample [m^2/s^2] (as ``rgd``).
    After the motion stops: nothing moves (no memory).
    """

    name: ClassVar[str] = "rgd-n"
    DEFAULTS: ClassVar[dict[str, float]] = {"gamma": 10.0, "v_min": 0.005}

    def __init__(self, initial_normal, **params: float) -> None:
        super().__init__(initial_normal, **params)
        self._gamma = self.params["gamma"]
        self._vmin_sq = self.params["v_min"] ** 2

    def _reset_state(self) -> None:
        self._speed_sq = 0.0

    def _advance(self, vx, vy, vz, speed_sq, dt):
        self._speed_sq = speed_sq
        nx, ny, nz = self._nx, self._ny, self._nz
        s = nx * vx + ny * vy + nz * vz
        k = -self._gamma * dt * s / (speed_sq + self._vmin_sq)
        return k * (vx - s * nx), k * (vy - s * ny), k * (vz - s * nz)

    def _excitation(self) -> float:
        return self._speed_sq
