"""The plate's pure motion law: angle, pose and true normal over time (no I/O, no clock)."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from ur_surface.plate.config import PlateMotionConfig

__all__ = ["PlateMotion", "smoothstep5"]


def smoothstep5(s: float) -> float:
    """Quintic smoothstep ``10 s^3 - 15 s^4 + 6 s^5`` on [0, 1], clamped outside.

    C2: value 0 -> 1, first and second derivatives 0 at both ends.
    """
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


class PlateMotion:
    """The plate's commanded pose and true normal as functions of time (pure; no I/O).

    Construct with the config and the plate robot's start TCP pose ``(6,)`` [m, rad rotvec],
    base frame. Times ``t`` [s] are measured from the start of the motion.
    """

    def __init__(self, cfg: PlateMotionConfig, start_pose_base: np.ndarray) -> None:
        start = np.asarray(start_pose_base, dtype=float)
        if start.shape != (6,) or not np.all(np.isfinite(start)):
            raise ValueError(f"start pose must be 6 finite numbers, got {start!r}")
        self.cfg = cfg
        self.start_pose_base = start.copy()
        self._R0 = Rotation.from_rotvec(start[3:])
        axis = np.asarray(cfg.axis_tcp, dtype=float)
        self._axis_tcp = axis / np.linalg.norm(axis)
        self._pivot_tcp = np.asarray(cfg.pivot_tcp, dtype=float)
        normal = np.asarray(cfg.normal_tcp, dtype=float)
        self._normal_tcp = normal / np.linalg.norm(normal)
        self._omega = 2.0 * math.pi * cfg.frequency  # [rad/s]
        # scalar copies for the per-tick arithmetic of pose() / normal()
        self._p0 = [float(v) for v in start[:3]]
        self._R0_rows = [[float(v) for v in row] for row in self._R0.as_matrix()]
        self._q0 = [float(v) for v in self._R0.as_quat()]  # scalar-last
        self._rv0 = [float(v) for v in start[3:]]
        self._axis = [float(v) for v in self._axis_tcp]
        self._pivot = [float(v) for v in self._pivot_tcp]
        self._n = [float(v) for v in self._normal_tcp]
        self._pivot_rot_terms = _rodrigues_terms(self._axis_tcp, self._pivot_tcp)
        self._normal_rot_terms = _rodrigues_terms(self._axis_tcp, self._normal_tcp)

    @property
    def duration(self) -> float:
        """Total motion time [s]."""
        return self.cfg.duration

    def envelope(self, t: float) -> float:
        """Amplitude envelope r(t) in [0, 1]: C2 ramp in, plateau, C2 ramp out; 0 outside."""
        cfg = self.cfg
        if t <= 0.0 or t >= cfg.duration:
            return 0.0
        r_in = 1.0 if cfg.ramp_in <= 0.0 else smoothstep5(t / cfg.ramp_in)
        r_out = 1.0 if cfg.ramp_out <= 0.0 else smoothstep5((cfg.duration - t) / cfg.ramp_out)
        return min(r_in, r_out)

    def angle(self, t: float) -> float:
        """theta(t) = r(t) A sin(2 pi f t + phi) [rad] (Sec. V's sinusoid, ramp envelope)."""
        return self.envelope(t) * self.cfg.amplitude * math.sin(self._omega * t + self.cfg.phase)

    def pose(self, t: float, out: np.ndarray | None = None) -> np.ndarray:
        """Commanded plate robot TCP pose (6,) [m, rad rotvec], base frame, at time t [s].

        ``R = R0 Rot(a, theta)`` composed as quaternions, ``p = p0 + R0 (c - Rot(a, theta) c)``
        with Rodrigues' formula; scalar arithmetic (a few microseconds, called every tick). The
        rotation vector is the one nearest the start pose's (no flip where ``|rotvec| = pi``).
        """
        return self.pose_at_angle(self.angle(t), out)

    def pose_at_angle(self, theta: float, out: np.ndarray | None = None) -> np.ndarray:
        """Commanded pose (6,) [m, rad rotvec], base frame, at plate angle ``theta`` [rad].

        :meth:`pose` is ``pose_at_angle(angle(t))``; the runner computes the angle once a tick.
        """
        if out is None:
            out = np.empty(6)
        s, c = math.sin(theta), math.cos(theta)
        # Rot(a, theta) c = c cos + (a x c) sin + a (a.c)(1 - cos); lever = c - Rot(a, theta) c
        (v0, v1, v2), (w0, w1, w2), (u0, u1, u2) = self._pivot_rot_terms
        k = 1.0 - c
        l0 = self._pivot[0] - (v0 * c + w0 * s + u0 * k)
        l1 = self._pivot[1] - (v1 * c + w1 * s + u1 * k)
        l2 = self._pivot[2] - (v2 * c + w2 * s + u2 * k)
        (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = self._R0_rows
        p0 = self._p0
        out[0] = p0[0] + a00 * l0 + a01 * l1 + a02 * l2
        out[1] = p0[1] + a10 * l0 + a11 * l1 + a12 * l2
        out[2] = p0[2] + a20 * l0 + a21 * l1 + a22 * l2
        # q = q0 (x) q_rel, scalar-last, q_rel = (a sin(theta/2), cos(theta/2))
        sh, ch = math.sin(0.5 * theta), math.cos(0.5 * theta)
        ax, ay, az = self._axis
        x0, y0, z0, w0 = self._q0
        x1, y1, z1 = ax * sh, ay * sh, az * sh
        w = w0 * ch - (x0 * x1 + y0 * y1 + z0 * z1)
        x = w0 * x1 + ch * x0 + (y0 * z1 - z0 * y1)
        y = w0 * y1 + ch * y0 + (z0 * x1 - x0 * z1)
        z = w0 * z1 + ch * z0 + (x0 * y1 - y0 * x1)
        if w < 0.0:
            x, y, z, w = -x, -y, -z, -w
        vn = math.sqrt(x * x + y * y + z * z)
        if vn < 1e-15:
            out[3] = out[4] = out[5] = 0.0
            return out
        angle = 2.0 * math.atan2(vn, w)
        k = angle / vn
        rx, ry, rz = x * k, y * k, z * k
        # the same rotation as (rotvec)(1 - 2 pi / angle): pick the one nearest the start's
        r0x, r0y, r0z = self._rv0
        f = 1.0 - 2.0 * math.pi / angle
        d_this = (rx - r0x) ** 2 + (ry - r0y) ** 2 + (rz - r0z) ** 2
        d_alt = (rx * f - r0x) ** 2 + (ry * f - r0y) ** 2 + (rz * f - r0z) ** 2
        if d_alt < d_this:
            rx, ry, rz = rx * f, ry * f, rz * f
        out[3], out[4], out[5] = rx, ry, rz
        return out

    def normal(self, t: float, out: np.ndarray | None = None) -> np.ndarray:
        """True outward plate normal (3,) [-], base frame, at time t [s]: ``R0 Rot(a, theta) n``."""
        return self.normal_at_angle(self.angle(t), out)

    def normal_at_angle(self, theta: float, out: np.ndarray | None = None) -> np.ndarray:
        """Outward plate normal (3,), base frame, at angle ``theta`` [rad]; see :meth:`normal`."""
        if out is None:
            out = np.empty(3)
        s, c = math.sin(theta), math.cos(theta)
        (v0, v1, v2), (w0, w1, w2), (u0, u1, u2) = self._normal_rot_terms
        k = 1.0 - c
        n0 = v0 * c + w0 * s + u0 * k
        n1 = v1 * c + w1 * s + u1 * k
        n2 = v2 * c + w2 * s + u2 * k
        (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = self._R0_rows
        out[0] = a00 * n0 + a01 * n1 + a02 * n2
        out[1] = a10 * n0 + a11 * n1 + a12 * n2
        out[2] = a20 * n0 + a21 * n1 + a22 * n2
        return out

    def normal_of_pose(self, pose_base: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The plate's outward normal (3,), base frame, when the tool is at ``pose_base`` (6,).

        ``R(rotvec) normal_tcp`` by Rodrigues' formula: the true normal of a *measured* pose
        (the plate robot's encoders), which lags the commanded one by the servo filter.
        """
        if out is None:
            out = np.empty(3)
        rx, ry, rz = float(pose_base[3]), float(pose_base[4]), float(pose_base[5])
        nx, ny, nz = self._n
        angle = math.sqrt(rx * rx + ry * ry + rz * rz)
        if angle < 1e-12:
            out[0], out[1], out[2] = nx, ny, nz
            return out
        kx, ky, kz = rx / angle, ry / angle, rz / angle
        s, c = math.sin(angle), math.cos(angle)
        kn = (kx * nx + ky * ny + kz * nz) * (1.0 - c)
        out[0] = nx * c + (ky * nz - kz * ny) * s + kx * kn
        out[1] = ny * c + (kz * nx - kx * nz) * s + ky * kn
        out[2] = nz * c + (kx * ny - ky * nx) * s + kz * kn
        return out


def _rodrigues_terms(axis: np.ndarray, v: np.ndarray) -> list[list[float]]:
    """``[v, a x v, a (a . v)]``: ``Rot(a, theta) v = v cos + (a x v) sin + a (a.v)(1 - cos)``."""
    return [
        [float(x) for x in v],
        [float(x) for x in np.cross(axis, v)],
        [float(x) for x in axis * float(axis @ v)],
    ]
