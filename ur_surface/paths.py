"""Desired paths on the surface: the paper's circle (Sec. V) and a path read from a CSV file.

A path is anchored at the pose where the follow phase starts (the contact pose after the
approach, ``start_pose_base``): :meth:`reset` fixes that anchor, then :meth:`sample` writes the
desired TCP position ``p_d`` (3,) [m] and rotation ``R_d`` (3, 3) (TCP axes in base) at time
``t`` [s] since the path start, base frame. The loop then aligns ``R_d``'s z-axis to the
estimate (Algorithm 1); the admittance's free-subspace stiffness pulls the tool along the path
while the contact direction is force-controlled (Algorithm 2), so a path given in the start
tool's plane is followed on a tilted or curved surface.

:attr:`plane_normal_base` (3,) is the unit normal of the plane the path lies in (for the
report's in-plane position error), pointing to the tool's side (``-z`` of the start tool).

Per-tick work is allocation-free: the circle is evaluated with :mod:`math`; the CSV path is
resampled once, at :meth:`reset`, on a grid of the nominal control period (positions linearly,
rotations by scipy's ``Slerp``) and looked up by index, with linear interpolation of positions
between grid points. The servo loop uses the float forms, :meth:`sample_floats` and
:meth:`rates_floats` (the same numbers as :meth:`sample` and :meth:`sample_rates`, returned as
tuples instead of written into arrays: no NumPy call per tick for the circle).
"""

from __future__ import annotations

import math
from pathlib import Path as _FsPath
from typing import Protocol

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ur_surface.config import CircleParams, CsvPathParams, PathConfig

_ZERO3 = (0.0, 0.0, 0.0)

#: a point or vector (x, y, z) and a rotation matrix's rows ((r00, r01, r02), ...), as floats
Floats3 = tuple[float, float, float]
Rows3x3 = tuple[Floats3, Floats3, Floats3]


class PathError(ValueError):
    """A path file is malformed or does not start at the contact pose."""


class DesiredPath(Protocol):
    """What the loop needs from a path."""

    plane_normal_base: np.ndarray
    plane_normal_xyz: Floats3  #: the same normal as three floats
    duration: float | None  #: [s] of defined motion (None: periodic, runs forever)
    rotates: bool  #: the orientation changes along the path (its rates may be non-zero)

    def reset(self, start_pose_base: np.ndarray) -> None:
        """Anchor the path at ``start_pose_base`` (6,), the contact pose, base frame."""
        ...

    def sample(self, t: float, position_out: np.ndarray, R_out: np.ndarray) -> None:
        """Write the desired position (3,) [m] and orientation (3, 3) at path time ``t`` [s]."""
        ...

    def sample_rates(
        self,
        t: float,
        velocity_out: np.ndarray,
        acceleration_out: np.ndarray,
        omega_out: np.ndarray,
        omega_dot_out: np.ndarray,
    ) -> None:
        """Write the path's rates at ``t`` [s] (velocity, acceleration, angular ones)."""
        ...

    def sample_floats(self, t: float) -> tuple[Floats3, Rows3x3]:
        """:meth:`sample` as floats: the position [m] and the orientation's rows, base frame."""
        ...

    def rates_floats(self, t: float) -> tuple[Floats3, Floats3, Floats3, Floats3]:
        """:meth:`sample_rates` as floats: velocity, acceleration, angular ones at ``t`` [s]."""
        ...


def _smooth_phase_rates(t: float, omega: float, ramp: float) -> tuple[float, float]:
    """First and second time derivative of :func:`_smooth_phase` [rad/s, rad/s^2]."""
    if t <= 0.0:
        return 0.0, 0.0
    if ramp <= 0.0 or t >= ramp:
        return omega, 0.0
    u = t / ramp
    return omega * (3.0 * u * u - 2.0 * u**3), omega * (6.0 * u - 6.0 * u * u) / ramp


def _smooth_phase(t: float, omega: float, ramp: float) -> float:
    """Phase [rad] with the angular speed ramped by smoothstep 3u^2 - 2u^3 over ``ramp`` [s]."""
    if t <= 0.0:
        return 0.0
    if ramp <= 0.0:
        return omega * t
    if t < ramp:
        u = t / ramp
        return omega * ramp * (u**3 - 0.5 * u**4)
    return omega * (0.5 * ramp + (t - ramp))


class CirclePath:
    """The paper's circle: radius ``r``, ``f`` revolutions per second, from the start pose.

    It lies in the start tool's xy plane, through the start point (centre ``p0 - r x0``); the
    orientation is held at the start one.

    ``p_d(t) = p0 + r (cos(th) - 1) x0 + r dir sin(th) y0``, ``th(t)`` = the phase with the
    angular speed ``2 pi f`` ramped in smoothly over ``ramp_time`` (no velocity step).
    """

    duration: float | None = None
    rotates = False  #: the orientation is held (its rates are zero)

    def __init__(self, params: CircleParams) -> None:
        self._r = params.radius
        self._omega = 2.0 * math.pi * params.frequency
        self._ramp = params.ramp_time
        self._dir = float(params.direction)
        self._p0 = np.zeros(3)
        self._x0 = np.array([1.0, 0.0, 0.0])
        self._y0 = np.array([0.0, 1.0, 0.0])
        self._R0 = np.eye(3)
        self.plane_normal_base = np.array([0.0, 0.0, 1.0])
        self.plane_normal_xyz = (0.0, 0.0, 1.0)
        self._axes = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))  # x0, y0 as floats (per tick)
        self._p0_floats = (0.0, 0.0, 0.0)
        self._R0_rows = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))  # R0's rows
        # (t, cos, sin) of the last phase: sample_rates at sample's t reuses them
        self._last = (math.nan, 1.0, 0.0)

    def reset(self, start_pose_base: np.ndarray) -> None:
        """Anchor the path at ``start_pose_base`` (6,), the contact pose, base frame."""
        pose = np.asarray(start_pose_base, dtype=float)
        self._p0[:] = pose[:3]
        self._R0[:] = Rotation.from_rotvec(pose[3:6]).as_matrix()
        self._x0[:] = self._R0[:, 0]
        self._y0[:] = self._R0[:, 1]
        self.plane_normal_base[:] = -self._R0[:, 2]
        self.plane_normal_xyz = tuple(self.plane_normal_base.tolist())
        self._axes = (tuple(self._x0.tolist()), tuple(self._y0.tolist()))
        self._p0_floats = tuple(self._p0.tolist())
        self._R0_rows = tuple(tuple(row) for row in self._R0.tolist())
        self._last = (math.nan, 1.0, 0.0)

    def sample(self, t: float, position_out: np.ndarray, R_out: np.ndarray) -> None:
        """Write the desired position (3,) [m] and orientation (3, 3) at path time ``t`` [s]."""
        position_out[0], position_out[1], position_out[2] = self.sample_floats(t)[0]
        R_out[...] = self._R0

    def sample_floats(self, t: float) -> tuple[Floats3, Rows3x3]:
        """:meth:`sample` as floats: ``((x, y, z), R_rows)`` [m], base frame.

        ``R_rows`` are the rows of the (held) start orientation, prepared at :meth:`reset`.
        """
        cos_th, sin_th = self._cos_sin(t)
        a = self._r * (cos_th - 1.0)
        b = self._r * self._dir * sin_th
        p0, p1, p2 = self._p0_floats
        (x0, x1, x2), (y0, y1, y2) = self._axes
        return (p0 + a * x0 + b * y0, p1 + a * x1 + b * y1, p2 + a * x2 + b * y2), self._R0_rows

    def _cos_sin(self, t: float) -> tuple[float, float]:
        """Cosine and sine of the phase at ``t`` (kept for the next call at the same ``t``)."""
        last = self._last
        if last[0] == t:
            return last[1], last[2]
        th = _smooth_phase(t, self._omega, self._ramp)
        cos_th, sin_th = math.cos(th), math.sin(th)
        self._last = (t, cos_th, sin_th)
        return cos_th, sin_th

    def sample_rates(
        self,
        t: float,
        velocity_out: np.ndarray,
        acceleration_out: np.ndarray,
        omega_out: np.ndarray,
        omega_dot_out: np.ndarray,
    ) -> None:
        """Velocity, acceleration, angular velocity and acceleration (3,) each, base frame.

        Velocity [m/s] and acceleration [m/s^2] of :meth:`sample`'s position; the orientation's
        angular velocity and acceleration are zero (held).
        """
        v, a, _, _ = self.rates_floats(t)
        velocity_out[0], velocity_out[1], velocity_out[2] = v
        acceleration_out[0], acceleration_out[1], acceleration_out[2] = a
        omega_out.fill(0.0)  # the orientation is held
        omega_dot_out.fill(0.0)

    def rates_floats(self, t: float) -> tuple[Floats3, Floats3, Floats3, Floats3]:
        """:meth:`sample_rates` as floats: ``(v, a, omega, omega_dot)``, base frame."""
        cos_th, sin_th = self._cos_sin(t)
        w, wd = _smooth_phase_rates(t, self._omega, self._ramp)
        c, s = self._r * cos_th, self._r * sin_th
        ta, tb = -s, self._dir * c  # d/dth of (a, b)
        na, nb = -c, -self._dir * s  # d2/dth2 of (a, b)
        (x0, x1, x2), (y0, y1, y2) = self._axes
        w2 = w * w
        t0, t1, t2 = ta * x0 + tb * y0, ta * x1 + tb * y1, ta * x2 + tb * y2
        acceleration = (wd * t0 + w2 * (na * x0 + nb * y0), wd * t1 + w2 * (na * x1 + nb * y1),
                        wd * t2 + w2 * (na * x2 + nb * y2))
        return (w * t0, w * t1, w * t2), acceleration, _ZERO3, _ZERO3  # orientation held


def read_pose_csv(file: str | _FsPath) -> np.ndarray:
    """Read a CSV of poses ``t, x, y, z, rx, ry, rz`` [s, m, rad rotvec] -> (N, 7).

    A first line that is not numeric is a header. At least two rows, finite values, strictly
    increasing ``t``; raises :class:`PathError` naming the file and the problem.
    """
    file = _FsPath(file)
    try:
        lines = file.read_text().splitlines()
    except OSError as exc:
        raise PathError(f"{file}: cannot read ({exc.strerror})") from None
    rows = []
    first = True
    for i, line in enumerate(lines):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        try:
            values = [float(p) for p in text.split(",")]
        except ValueError:
            if first:  # a header line
                first = False
                continue
            raise PathError(f"{file}:{i + 1}: expected 7 numbers, got {text!r}") from None
        first = False
        if len(values) != 7:
            raise PathError(f"{file}:{i + 1}: expected 7 columns t,x,y,z,rx,ry,rz, got {text!r}")
        rows.append(values)
    data = np.array(rows, dtype=float).reshape(-1, 7)
    if data.shape[0] < 2:
        raise PathError(f"{file}: expected at least 2 poses, got {data.shape[0]}")
    if not np.all(np.isfinite(data)):
        raise PathError(f"{file}: contains NaN or infinite values")
    if not np.all(np.diff(data[:, 0]) > 0.0):
        raise PathError(f"{file}: the time column t must increase strictly")
    return data


class CsvPath:
    """A path of poses from a CSV file, relative to the start tool frame or absolute (base).

    ``frame: start_tool``: ``p = p0 + R0 p_rel``, ``R = R0 R_rel`` (the first row should be the
    zero pose); ``frame: base``: absolute poses, whose first one must be within
    ``start_tolerance`` [m] of the contact point. Time is shifted so the first row is t = 0;
    after the last row the last pose is held. Resampled at ``period`` [s] on :meth:`reset`.
    """

    def __init__(
        self, params: CsvPathParams, period: float, start_tolerance: float = 0.005
    ) -> None:
        if params.file is None:
            raise PathError("task.path.csv.file is not set")
        self._data = read_pose_csv(params.file)
        self._file = params.file
        self._frame = params.frame
        self._period = period
        self._tol = start_tolerance
        self._data[:, 0] -= self._data[0, 0]
        self.duration: float | None = float(self._data[-1, 0])
        n = math.floor(self.duration / period) + 2
        self._grid_t = np.arange(n) * period
        self._p = np.zeros((n, 3))
        self._R = np.zeros((n, 3, 3))
        self._v = np.zeros((n, 3))  # rates on the grid (for the feed-forward)
        self._a = np.zeros((n, 3))
        self._w = np.zeros((n, 3))
        self._wd = np.zeros((n, 3))
        self._last = n - 1
        self.plane_normal_base = np.array([0.0, 0.0, 1.0])
        self.plane_normal_xyz = (0.0, 0.0, 1.0)
        self.rotates = bool(np.ptp(self._data[:, 4:7], axis=0).max() > 0.0)

    def reset(self, start_pose_base: np.ndarray) -> None:
        """Anchor the path at ``start_pose_base`` (6,), the contact pose, base frame."""
        pose = np.asarray(start_pose_base, dtype=float)
        t = self._data[:, 0]
        tg = np.minimum(self._grid_t, t[-1])
        p_rel = np.column_stack([np.interp(tg, t, self._data[:, k]) for k in (1, 2, 3)])
        rots = Slerp(t, Rotation.from_rotvec(self._data[:, 4:7]))(tg)
        if self._frame == "start_tool":
            R0 = Rotation.from_rotvec(pose[3:6])
            self._p[:] = pose[:3] + R0.apply(p_rel)
            self._R[:] = (R0 * rots).as_matrix()
        else:
            self._p[:] = p_rel
            self._R[:] = rots.as_matrix()
            gap = float(np.linalg.norm(self._p[0] - pose[:3]))
            if gap > self._tol:
                raise PathError(
                    f"{self._file}: the path starts {gap * 1e3:.1f} mm from the contact point "
                    f"(allowed {self._tol * 1e3:.1f} mm); use frame: start_tool or move the start"
                )
        rows = Rotation.from_rotvec(self._data[:, 4:7])
        if self._frame == "start_tool":
            self._grid_rates(t, pose[:3] + R0.apply(self._data[:, 1:4]), R0 * rows)
        else:
            self._grid_rates(t, self._data[:, 1:4], rows)
        z_tool = Rotation.from_rotvec(pose[3:6]).as_matrix()[:, 2]
        centred = self._p - self._p.mean(axis=0)
        _, s, vt = np.linalg.svd(centred, full_matrices=False)
        normal = vt[2] if s.size == 3 and s[1] > 1e-6 and s[2] < 0.1 * s[1] else -z_tool
        if float(normal @ z_tool) > 0.0:
            normal = -normal
        self.plane_normal_base[:] = normal / np.linalg.norm(normal)
        self.plane_normal_xyz = tuple(self.plane_normal_base.tolist())

    def _grid_rates(self, t: np.ndarray, p_rows: np.ndarray, rots: Rotation) -> None:
        """Velocity, acceleration, angular velocity and acceleration on the grid, base frame.

        Central differences on the file's own rows, interpolated linearly onto the grid; zero
        from the last row on, where the pose is held.
        """
        tg = self._grid_t
        v = np.gradient(p_rows, t, axis=0)
        a = np.gradient(v, t, axis=0)
        step = (rots[1:] * rots[:-1].inv()).as_rotvec() / np.diff(t)[:, None]
        w = np.empty_like(p_rows)  # base-frame angular velocity, central between the rows
        w[1:-1] = 0.5 * (step[1:] + step[:-1])
        w[0], w[-1] = step[0], step[-1]
        wd = np.gradient(w, t, axis=0)
        for grid, rows in ((self._v, v), (self._a, a), (self._w, w), (self._wd, wd)):
            for k in range(3):
                grid[:, k] = np.interp(tg, t, rows[:, k])
            grid[tg >= t[-1]] = 0.0

    def _index(self, t: float) -> tuple[int, float]:
        x = t / self._period
        if x <= 0.0:
            return 0, 0.0
        if x >= self._last:
            return self._last, 0.0
        i = int(x)
        return i, x - i

    def sample_rates(
        self,
        t: float,
        velocity_out: np.ndarray,
        acceleration_out: np.ndarray,
        omega_out: np.ndarray,
        omega_dot_out: np.ndarray,
    ) -> None:
        """Velocity, acceleration, angular velocity and acceleration (3,) at ``t`` [s], base frame.

        Of the resampled path at the nearest grid point; zero before the start and once the
        last pose is held.
        """
        i, frac = self._index(t)
        if t < 0.0:
            i = -1
        j = i if frac < 0.5 else i + 1
        for out, grid in ((velocity_out, self._v), (acceleration_out, self._a),
                          (omega_out, self._w), (omega_dot_out, self._wd)):
            if j < 0:
                out[:] = 0.0
            else:
                out[:] = grid[j]

    def sample(self, t: float, position_out: np.ndarray, R_out: np.ndarray) -> None:
        """Write the desired position (3,) [m] and orientation (3, 3) at path time ``t`` [s]."""
        i, frac = self._index(t)
        p = self._p
        if frac > 0.0:
            a, b = p[i], p[i + 1]
            position_out[0] = a[0] + frac * (b[0] - a[0])
            position_out[1] = a[1] + frac * (b[1] - a[1])
            position_out[2] = a[2] + frac * (b[2] - a[2])
        else:
            position_out[:] = p[i]
        R_out[:] = self._R[i if frac < 0.5 else i + 1]

    def sample_floats(self, t: float) -> tuple[Floats3, Rows3x3]:
        """:meth:`sample` as floats: ``((x, y, z), R_rows)`` [m], base frame."""
        i, frac = self._index(t)
        if frac > 0.0:
            (ax, ay, az), (bx, by, bz) = self._p[i : i + 2].tolist()
            p = (ax + frac * (bx - ax), ay + frac * (by - ay), az + frac * (bz - az))
        else:
            p = tuple(self._p[i].tolist())
        R = self._R[i if frac < 0.5 else i + 1].tolist()
        return p, (tuple(R[0]), tuple(R[1]), tuple(R[2]))

    def rates_floats(self, t: float) -> tuple[Floats3, Floats3, Floats3, Floats3]:
        """:meth:`sample_rates` as floats: ``(v, a, omega, omega_dot)``, base frame."""
        i, frac = self._index(t)
        if t < 0.0:
            return _ZERO3, _ZERO3, _ZERO3, _ZERO3
        j = i if frac < 0.5 else i + 1
        v, a, w, wd = (tuple(grid[j].tolist()) for grid in (self._v, self._a, self._w, self._wd))
        return v, a, w, wd


def make_path(cfg: PathConfig, period: float) -> CirclePath | CsvPath:
    """The configured path (``task.path``); ``period`` [s] is the nominal control period."""
    if cfg.kind == "circle":
        return CirclePath(cfg.circle)
    return CsvPath(cfg.csv, period)
