"""The second robot of the paper's experiment (Sec. V, Fig. 3): it holds the plate and rotates it.

The plate robot rotates its tool about a fixed axis through a pivot, both given in the plate
robot's tool frame at the start pose, with the paper's sinusoid

    theta(t) = r(t) * A * sin(2 pi f t + phi),  A = pi/12 rad, f = 1/(4 pi) Hz  (Sec. V)

where ``r(t)`` is a C2 amplitude envelope (quintic smoothstep ramp in over ``ramp_in`` seconds,
ramp out over ``ramp_out`` seconds at the end of ``duration``), so position, velocity and
acceleration of the commanded pose are continuous and start and end at rest.

Commanded pose (base frame, UR convention) from the start pose ``T0 = (p0, R0)``::

    R(t) = R0 Rot(axis_tcp, theta)
    p(t) = p0 + R0 (c - Rot(axis_tcp, theta) c)       c = pivot_tcp   (the pivot stays fixed)

True outward plate normal (base frame): ``n(t) = R(t) normal_tcp``.

Three layers, pure to impure:

- :class:`PlateMotionConfig` -- the config's ``plate:`` section (frozen, validated).
- :class:`PlateMotion` -- the pure motion law: :meth:`PlateMotion.angle`,
  :meth:`PlateMotion.pose`, :meth:`PlateMotion.normal`. No I/O, no clock.
- :class:`PlateRunner` -- streams ``servo_l`` through a :class:`~ur_surface.drivers.base.Driver`
  from the robot's current pose and records the true normal with controller time and host time.
  :meth:`PlateRunner.step` is one tick (for lock step inside the in-process simulation);
  :meth:`PlateRunner.run` is the free-running, paced loop for hardware (signals handled, stop on
  every way out, never resumes after a fault).
"""

from ur_surface.plate.config import PlateMotionConfig
from ur_surface.plate.motion import PlateMotion, smoothstep5
from ur_surface.plate.runner import (
    PLATE_LOG_COLUMNS,
    PLATE_ROW_WIDTH,
    STALE_TIMEOUT,
    PlateRunner,
    PlateStatus,
    RowSink,
)

__all__ = [
    "PLATE_LOG_COLUMNS",
    "PLATE_ROW_WIDTH",
    "STALE_TIMEOUT",
    "PlateMotion",
    "PlateMotionConfig",
    "PlateRunner",
    "PlateStatus",
    "RowSink",
    "smoothstep5",
]
