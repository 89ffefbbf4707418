"""The ``plate:`` section of a config: the plate robot's sinusoidal rotation."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ur_surface.fields import spec

__all__ = ["PlateMotionConfig"]


@dataclass(frozen=True)
class PlateMotionConfig:
    """The ``plate:`` section of a config: the plate robot's sinusoidal rotation (Sec. V).

    The defaults are the paper's motion in the simulated cell of :mod:`ur_surface_sim.params`:
    there the plate robot's tool z points horizontally at the follower and the plate's outward
    normal is its tool +x (up), so rotating about tool y tilts the plate about the world y axis.
    """

    amplitude: float = spec(
        math.pi / 12, "rad", "amplitude A of theta(t) = A sin(2 pi f t) (paper: pi/12)",
        min=0.0, max=math.pi / 4,
    )
    frequency: float = spec(
        1.0 / (4.0 * math.pi), "Hz", "frequency f of the sinusoid (paper: 1/(4 pi))",
        min=0.0, max=2.0,
    )
    phase: float = spec(
        0.0, "rad", "phase phi of theta(t) = r(t) A sin(2 pi f t + phi) (paper: 0); the ramp "
        "still starts the motion at rest. E.g. to give a simulation the plate phase a "
        "two-robot run had", min=-2.0 * math.pi, max=2.0 * math.pi,
    )
    axis_tcp: tuple[float, float, float] = spec(
        (0.0, 1.0, 0.0), "-", "rotation axis in the plate robot's tool frame at the start "
        "pose (normalised on use; must be non-zero); must lie in the plate",
    )
    pivot_tcp: tuple[float, float, float] = spec(
        (0.0, 0.0, 0.0), "m", "point the axis passes through, plate robot's tool frame at "
        "the start pose (e.g. the plate centre)",
    )
    normal_tcp: tuple[float, float, float] = spec(
        (1.0, 0.0, 0.0), "-", "outward plate normal in the plate robot's tool frame "
        "(normalised on use; must be non-zero); the default matches "
        "ur_surface_sim.params' cell",
    )
    ramp_in: float = spec(
        2.0, "s", "C2 (quintic) amplitude ramp-in time", min=0.0, max=60.0
    )
    ramp_out: float = spec(
        2.0, "s", "C2 (quintic) amplitude ramp-out time at the end", min=0.0, max=60.0
    )
    base_pose_follower: tuple[float, ...] | None = spec(
        None, "m, rad", "pose (6,) of the plate robot's base frame in the follower's base "
        "frame: the plate log's normals are in the plate robot's base, "
        "`ur-surface report --plate` rotates them into the follower's with it (only the "
        "rotation matters); null: not calibrated (the report then asks for it)",
    )
    duration: float = spec(
        70.0, "s", "total motion time, ramps included; the plate is back at its start pose "
        "at the end", min=0.0, max=86400.0,
    )

    def __post_init__(self) -> None:
        for name in ("amplitude", "frequency", "ramp_in", "ramp_out", "duration"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0.0:
                raise ValueError(f"plate.{name}: expected a finite number >= 0, got {value!r}")
        if not isinstance(self.phase, (int, float)) or not abs(self.phase) <= 2.0 * math.pi:
            raise ValueError(f"plate.phase: expected a number in [-2 pi, 2 pi], got "
                             f"{self.phase!r}")
        for name in ("axis_tcp", "pivot_tcp", "normal_tcp"):
            value = getattr(self, name)
            if len(value) != 3 or not all(
                isinstance(v, (int, float)) and math.isfinite(v) for v in value
            ):
                raise ValueError(f"plate.{name}: expected 3 finite numbers, got {value!r}")
        base = self.base_pose_follower
        if base is not None and (len(base) != 6 or not all(
            isinstance(v, (int, float)) and math.isfinite(v) for v in base
        )):
            raise ValueError(f"plate.base_pose_follower: expected 6 finite numbers, got {base!r}")
        for name in ("axis_tcp", "normal_tcp"):
            if math.hypot(*getattr(self, name)) < 1e-9:
                raise ValueError(f"plate.{name}: expected a non-zero vector")
        axis = np.asarray(self.axis_tcp, dtype=float)
        normal = np.asarray(self.normal_tcp, dtype=float)
        if abs(axis @ normal) > (1.0 - 1e-6) * np.linalg.norm(axis) * np.linalg.norm(normal):
            raise ValueError("plate.axis_tcp: parallel to plate.normal_tcp, the plate can not tilt")
        if self.ramp_in + self.ramp_out > self.duration:
            raise ValueError(
                f"plate.ramp_in + plate.ramp_out ({self.ramp_in + self.ramp_out} s) must not "
                f"exceed plate.duration ({self.duration} s)"
            )
