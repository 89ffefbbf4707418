"""Feed-forward of the known path ahead of the servoL tracking lag (pure maths).

servoL does not put the TCP at the pose it was sent: the arm follows it through the lookahead
filter and the proportional gain, on real e-series arms about ``lookahead_time`` late (~34 ms at
0.03 s, users' measurements; see ``docs/simulation-servo.md``). At 157 mm/s a 0.1 s lag is
15.7 mm behind the path. The path is known in advance, so the controller commands the reference
through the inverse of a servo model instead of ``x_d(t)`` itself.

Servo model (the one the mock implements, :mod:`ur_surface_sim.plant`): two cascaded first-order
lags with time constants ``T/2``, ``G(s) = 1 / (1 + s T/2)^2`` (low-frequency delay ``T``). Its
inverse applied to the path is exact in the derivatives the path gives::

    x_ref = x_d + T x_d' + T^2/4 x_d''                    (position, m)
    R_ref = Exp(T w_d + T^2/4 w_d') R_d                    (orientation, base-frame rates)

Only the exogenous reference moves, and only in the free plane of the task: the lead is
projected onto the path plane (normal ``m``, fixed at the path's start), so neither the
estimate nor the measurement enters it and the force loop's transfer function is unchanged.
(Projecting onto the *estimated* tangent plane instead couples the estimate into the command
along the normal: in the fast scenario it doubled the normal-force standard deviation.) The
admittance's compliant offset ``x_e`` is not fed forward: it is added to the reference after
the lead (``x_c = x_ref + x_e``).

Optionally (``tangent_plane``) the free-plane reference is also taken into the estimated tangent
plane at the contact point: a path given in a fixed plane (normal ``m``, the path plane) lies
above or below a tilted surface; the force loop puts the tool on the surface *along n_hat*, which
shifts the tool in the path plane by ``depth tan(tilt)``. The reference is moved along ``m`` onto
the tangent plane through the compliant point, keeping its projection into the path plane, and
again only the tangential part of that move is applied.

The lead is scaled by :func:`lead_scale` (smoothstep in over ``ramp`` after the path starts and
out over ``ramp`` before it ends), so the command has no jump at either end.

Everything here is floats in, floats out (or into preallocated arrays): no allocation per tick.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "GAIN_LAG_FACTOR",
    "LAG_ORDER",
    "PathFeedForward",
    "lead_point",
    "lead_position",
    "lead_rotation",
    "lead_scale",
    "servo_lag_time",
    "smoothstep",
    "tangent_plane_shift",
]

#: servoL's proportional gain adds about ``GAIN_LAG_FACTOR / gain`` [s] of lag to the lookahead
#: time (two first-order stages of ``1 / gain`` each; the mock's ``sim.plant.gain_factor``).
GAIN_LAG_FACTOR = 2.0
#: the servo model's number of equal first-order stages (``G(s) = 1 / (1 + s T/N)^N``)
LAG_ORDER = 2

_ZERO3 = (0.0, 0.0, 0.0)


def servo_lag_time(lookahead_time: float, gain: float) -> float:
    """Equivalent servoL tracking lag [s]: ``lookahead_time + GAIN_LAG_FACTOR / gain``.

    The default of ``controller.feedforward_time`` (0.1 s, gain 300 -> 0.1067 s; 0.03 s, gain
    500 -> 0.034 s, the delay users measure on e-series arms).
    """
    return float(lookahead_time) + GAIN_LAG_FACTOR / float(gain)


def smoothstep(u: float) -> float:
    """``3u^2 - 2u^3`` on [0, 1], clamped outside (0 at u <= 0, 1 at u >= 1)."""
    if u <= 0.0:
        return 0.0
    if u >= 1.0:
        return 1.0
    return u * u * (3.0 - 2.0 * u)


def lead_scale(t: float, t_end: float, ramp: float) -> float:
    """Weight [0, 1] of the lead at path time ``t`` [s] of a path that ends at ``t_end`` [s].

    Smoothstep from 0 to 1 over ``[0, ramp]`` and back to 0 over ``[t_end - ramp, t_end]``
    (``t_end = inf``: never ramps out). ``ramp <= 0``: 1 inside ``[0, t_end)``, else 0.
    """
    if ramp <= 0.0:
        return 1.0 if 0.0 <= t < t_end else 0.0
    return smoothstep(t / ramp) * smoothstep((t_end - t) / ramp)


def lead_position(
    p_d: np.ndarray,
    v_d: np.ndarray,
    a_d: np.ndarray,
    lead: float,
    m: np.ndarray,
    out: np.ndarray,
    shift: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """``out = p_d + P_m (lead v_d + lead^2/4 a_d) + shift`` (3,) [m], ``P_m = I - m m^T``.

    ``p_d, v_d, a_d`` (3,) the path's position [m], velocity [m/s] and acceleration [m/s^2]
    at the current time, base frame; ``lead`` [s] the (ramped) feed-forward time; ``m`` (3,)
    the unit normal of the path plane (the lead stays in the free plane of the task, a fixed
    projection: nothing of the estimate or the measurement enters it); ``shift`` (3,) [m] the
    tangent-plane move of :func:`tangent_plane_shift`, added as is.
    """
    out[0], out[1], out[2] = lead_point(
        p_d.tolist(), v_d.tolist(), a_d.tolist(), lead, m.tolist(), shift)
    return out


def lead_point(p_d, v_d, a_d, lead: float, m, shift) -> tuple[float, float, float]:
    """:func:`lead_position` on float triples (lists or tuples), returning the point."""
    px, py, pz = p_d
    vx, vy, vz = v_d
    ax, ay, az = a_d
    mx, my, mz = m
    c = 0.25 * lead * lead
    dx = lead * vx + c * ax
    dy = lead * vy + c * ay
    dz = lead * vz + c * az
    dm = dx * mx + dy * my + dz * mz
    sx, sy, sz = shift
    return px + dx - dm * mx + sx, py + dy - dm * my + sy, pz + dz - dm * mz + sz


def tangent_plane_shift(
    x_e: tuple[float, float, float],
    n: tuple[float, float, float],
    m: np.ndarray,
    min_cos: float = 0.5,
) -> tuple[float, float, float]:
    """Tangential move [m] that takes the reference into the estimated tangent plane.

    The compliant point is ``x_d + x_e`` (``x_e`` the admittance's offset, base frame); the
    point ``x_d + b m`` (same projection into the path plane as ``x_d``) lies on the plane
    through it with normal ``n`` when ``b = (x_e . n) / (m . n)``. Returns the tangential part
    ``(I - n n^T) b m`` (3,): the reference's component along ``n`` is left alone (the force
    loop owns it). Zero when ``|m . n| < min_cos`` (estimate far from the path plane). ``m``
    (3,): an array, or floats (a list or tuple).
    """
    mx, my, mz = m.tolist() if type(m) is np.ndarray else m
    nx, ny, nz = n
    mn = mx * nx + my * ny + mz * nz
    if abs(mn) < min_cos:
        return _ZERO3
    b = (x_e[0] * nx + x_e[1] * ny + x_e[2] * nz) / mn
    return b * (mx - mn * nx), b * (my - mn * ny), b * (mz - mn * nz)


def lead_rotation(
    R_d: np.ndarray, w_d: np.ndarray, wd_d: np.ndarray, lead: float, out: np.ndarray
) -> np.ndarray:
    """``out = Exp(lead w_d + lead^2/4 w_d') R_d`` (3, 3), base-frame angular rates.

    ``R_d`` (3, 3) the path's rotation, ``w_d`` (3,) [rad/s] its angular velocity and ``wd_d``
    (3,) [rad/s^2] its angular acceleration, base frame: arrays, or (the paths' float forms)
    float triples and ``R_d`` as a tuple of three row tuples. Rodrigues' formula on floats;
    returns ``out`` (a copy of ``R_d`` when the rotation is below 1e-12 rad).
    """
    c = 0.25 * lead * lead
    wx, wy, wz = w_d if type(w_d) is tuple else w_d.tolist()
    ax, ay, az = wd_d if type(wd_d) is tuple else wd_d.tolist()
    rx, ry, rz = lead * wx + c * ax, lead * wy + c * ay, lead * wz + c * az
    th = math.sqrt(rx * rx + ry * ry + rz * rz)
    if th < 1e-12:
        out[:] = R_d
        return out
    kx, ky, kz = rx / th, ry / th, rz / th
    s, v = math.sin(th), 1.0 - math.cos(th)
    E = (
        (1.0 - v * (ky * ky + kz * kz), v * kx * ky - s * kz, v * kx * kz + s * ky),
        (v * kx * ky + s * kz, 1.0 - v * (kx * kx + kz * kz), v * ky * kz - s * kx),
        (v * kx * kz - s * ky, v * ky * kz + s * kx, 1.0 - v * (kx * kx + ky * ky)),
    )
    Rd = R_d if type(R_d) is tuple else R_d.tolist()
    for i in range(3):
        e0, e1, e2 = E[i]
        for j in range(3):
            out[i, j] = e0 * Rd[0][j] + e1 * Rd[1][j] + e2 * Rd[2][j]
    return out


class PathFeedForward:
    """The feed-forward of one run: its constants and buffers, prepared before the loop.

    Parameters
    ----------
    lead_time : float
        ``controller.feedforward_time`` resolved [s] (0: no lead).
    ramp : float
        ``controller.feedforward_ramp`` [s].
    tangent_plane : bool
        ``controller.feedforward_tangent_plane``.
    t_end : float
        Path time [s] at which the lead must be back to zero (the end of the follow phase or
        of a CSV path, whichever comes first).
    """

    def __init__(self, lead_time: float, ramp: float, tangent_plane: bool, t_end: float) -> None:
        self.lead_time = float(lead_time)
        self.ramp = float(ramp)
        self.tangent_plane = bool(tangent_plane)
        self.t_end = float(t_end)
        self.active = self.lead_time > 0.0 or self.tangent_plane
        self._ramped = self.ramp > 0.0  # (ramp <= 0: lead_scale is 0 at t_end itself)
        self._p_ref = np.zeros(3)
        self._R_ref = np.eye(3)

    @classmethod
    def from_config(cls, config, path_duration: float | None) -> PathFeedForward:
        """From a :class:`ur_surface.config.Config` (``None`` lead: the servo model's lag)."""
        c, robot = config.controller, config.robot
        lead = c.feedforward_time
        if lead is None:
            lead = servo_lag_time(robot.lookahead_time, robot.gain)
        t_end = config.task.follow_duration
        if path_duration is not None:
            t_end = min(t_end, path_duration)
        return cls(lead, c.feedforward_ramp, c.feedforward_tangent_plane, t_end)

    def reference(
        self, path, controller, t_path: float, p_d: np.ndarray, R_d: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The reference of one follow tick, after ``path.sample(t_path, p_d, R_d)``.

        Returns the rotation for Algorithm 1 (3, 3) and the position reference (3,) for the
        admittance (:meth:`AdaptiveAdmittanceController.admit`'s ``position_ref_base``); views
        of buffers owned here (``R_d`` and None when inactive). :meth:`reference_floats` on
        arrays.
        """
        R_ref, p_ref = self.reference_floats(path, controller, t_path, tuple(p_d.tolist()), R_d)
        if p_ref is None:
            return R_ref, None
        out = self._p_ref
        out[0], out[1], out[2] = p_ref
        return R_ref, out

    def reference_floats(self, path, controller, t_path: float, p_d, R_d):
        """The reference of one follow tick, after ``p_d, R_d = path.sample_floats(t_path)``.

        ``p_d`` (x, y, z) [m] and ``R_d`` (the rows, or a (3, 3) array), base frame. Returns
        ``(R_ref, p_ref)``: the rotation for Algorithm 1 (``R_d`` itself, or the lead rotation
        in a (3, 3) buffer owned here when the path rotates) and the position reference
        ``x_ref`` (x, y, z) [m] for :meth:`AdaptiveAdmittanceController.admit`'s
        ``position_ref_base`` (None when inactive). Allocation-free (floats only).
        """
        if not self.active:
            return R_d, None
        t_end, ramp = self.t_end, self.ramp
        if self._ramped and ramp <= t_path and ramp <= t_end - t_path:
            lead = self.lead_time  # between the ramps lead_scale is 1.0 exactly
        else:
            lead = self.lead_time * lead_scale(t_path, t_end, ramp)
        v, a, w, wd = path.rates_floats(t_path)
        R_ref = R_d
        if path.rotates:
            R_ref = lead_rotation(R_d, w, wd, lead, self._R_ref)
        p_ref = controller.lead_reference_floats(
            p_d, v, a, lead, path.plane_normal_xyz, self.tangent_plane)
        return R_ref, p_ref
