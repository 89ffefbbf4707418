"""Parameters of the simulated world: the ``sim:`` section of the configuration.

Frozen dataclasses with defaults, one per sub-section; every leaf field is declared with
:func:`ur_surface.fields.spec` (unit, doc, bounds) so that the generic validator in
:mod:`ur_surface.config` can range-check it and name the key. Vectors are tuples. Nothing here
computes physics; :mod:`ur_surface_sim.world` builds the world from a :class:`SimConfig`.

Frames: ``world`` is the frame robots' bases are placed in (z up). A robot's ``base`` and
``flange`` frames are UR's. Poses are UR poses: position [m] + rotation vector [rad].

The defaults are the paper's Fig. 3 cell: the follower UR5e at the world origin presses a tool
down onto a plate that a second UR5e (``plate``) holds horizontally, its flange pointing at the
follower, with the plate's centre 0.2 m in front of its flange at world (0.45, 0, 0.2). Both arms
reach a 50 mm circle on the plate, tool pointing down, with the plate tilted by +-pi/12 about
the world y or x axis through its centre (checked by ``tests/sim/test_kinematics.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from ur_surface.fields import spec
from ur_surface.robot_models import DEFAULT_MODEL, MODEL_NAMES, ur_model

_PI = math.pi


def _check_length(name: str, values: tuple, n: int) -> None:
    """``name: expected n values ...`` (the config parser reports it under the field's key)."""
    if len(values) != n:
        raise ValueError(f"{name}: expected a list of {n} numbers, got {len(values)}")


# --- plant: one simulated arm ---------------------------------------------------------------



@dataclass(frozen=True)
class PlantParams:
    """Servo tracking and kinematic limits of the simulated arms (:mod:`ur_surface_sim.plant`).

    servoL is modelled as two cascaded first-order lags in joint space on the IK of the
    Cartesian target, total equivalent delay
    ``T = lookahead_factor * lookahead_time + gain_factor / gain`` (each stage ``T / 2``), which
    reproduces the ~lookahead-time lag a real e-series shows behind servoL targets.
    """

    lookahead_factor: float = spec(
        1.0, "-", "servoL lag per second of lookahead_time (T = f*lookahead + g/gain)",
        min=0.0, max=10.0
    )
    gain_factor: float = spec(
        2.0, "s", "servoL lag term divided by servoL gain (T = f*lookahead + g/gain)",
        min=0.0, max=100.0
    )
    q_min: tuple[float, ...] | None = spec(
        None, "rad", "lower joint limits (6,); null: the arm model's (UR datasheet)"
    )
    q_max: tuple[float, ...] | None = spec(
        None, "rad", "upper joint limits (6,); null: the arm model's (UR datasheet)"
    )
    qd_max: tuple[float, ...] | None = spec(
        None, "rad/s", "joint speed limits (6,), exceeding one is a protective stop; null: "
        "the arm model's (UR datasheet)"
    )
    reach_tolerance: float = spec(
        1e-3, "m", "IK tracking residual beyond which the target is out of reach", min=1e-6, max=0.1
    )
    reach_tolerance_rot: float = spec(
        0.02, "rad", "IK orientation residual beyond which the target is out of reach",
        min=1e-6, max=1.0
    )
    ik_damping: float = spec(
        1e-3, "-", "damping of the damped-least-squares IK step (lambda, m)", min=1e-9, max=1.0
    )
    force_limit: float = spec(
        150.0, "N", "contact force magnitude that triggers a protective stop (UR default)", min=1.0,
        max=1e4,
    )
    stop_deceleration: float = spec(
        5.0, "m/s^2", "Cartesian deceleration of a protective / safeguard / e-stop",
        min=0.1, max=100.0
    )

    def __post_init__(self) -> None:
        for name in ("q_min", "q_max", "qd_max"):
            if getattr(self, name) is not None:
                _check_length(name, getattr(self, name), 6)
        if self.q_min is not None or self.q_max is not None:  # a null one: the model's (the
            m = ur_model(DEFAULT_MODEL)  # same on every model; limits() checks the arm's own)
            check_joint_limits(self.q_min or m.q_min, self.q_max or m.q_max)
        if self.qd_max is not None and not all(v > 0.0 for v in self.qd_max):
            raise ValueError(f"qd_max: expected positive joint speed limits, got {self.qd_max}")

    def limits(self, model: str) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """``(q_min, q_max, qd_max)`` (6,) each [rad, rad/s] of an arm ``model``: these
        parameters where set, the model's published figures (:mod:`ur_surface.robot_models`)
        where null."""
        m = ur_model(model)
        q_min = self.q_min if self.q_min is not None else m.q_min
        q_max = self.q_max if self.q_max is not None else m.q_max
        try:
            check_joint_limits(q_min, q_max)
        except ValueError as exc:  # one of the two is the model's
            raise ValueError(f"plant.{exc}") from None
        return q_min, q_max, self.qd_max if self.qd_max is not None else m.qd_max


def check_joint_limits(q_min: tuple[float, ...], q_max: tuple[float, ...]) -> None:
    """ValueError ``q_min: expected q_min[i] < q_max[i] ...`` unless every pair is ordered."""
    for i, (lo, hi) in enumerate(zip(q_min, q_max, strict=True)):
        if not lo < hi:
            raise ValueError(f"q_min: expected q_min[{i}] < q_max[{i}], got {lo} and {hi}")


# --- contact and F/T sensor -----------------------------------------------------------------


@dataclass(frozen=True)
class ContactParams:
    """Tool-tip contact with a surface (:mod:`ur_surface_sim.contact`): penalty normal force +
    friction.

    ``f_n = max(0, stiffness * depth + damping * depth_rate)``; friction
    ``f_t = -mu f_n v_t / max(|v_t|, stick_velocity)`` (regularised Coulomb: viscous inside the
    stick band, Coulomb outside).
    """

    stiffness: float = spec(
        5.0e3, "N/m", "normal contact stiffness (tool + surface)", min=1.0, max=1e8
    )
    damping: float = spec(50.0, "N s/m", "normal contact damping", min=0.0, max=1e6)
    friction: float = spec(
        0.05, "-", "Coulomb friction coefficient mu (along the surface's local x axis)",
        min=0.0, max=2.0,
    )
    friction_y: float | None = spec(
        None, "-", "friction coefficient along the surface's local y axis (anisotropic "
        "friction); null: the same as friction", min=0.0, max=2.0,
    )
    stick_velocity: float = spec(
        1e-3, "m/s", "tangential speed below which friction is regularised (stick band)",
        min=1e-6, max=1.0
    )


@dataclass(frozen=True)
class FtParams:
    """Built-in F/T sensor as seen through ``actual_TCP_force`` (noise + bias, zeroable)."""

    force_noise_std: float = spec(
        0.3, "N", "white noise std of each force component", min=0.0, max=100.0
    )
    torque_noise_std: float = spec(
        0.01, "Nm", "white noise std of each torque component", min=0.0, max=10.0
    )
    bias: tuple[float, ...] = spec(
        (1.5, -0.8, 2.5, 0.05, -0.03, 0.02),
        "N, Nm",
        "sensor bias (6,) added to the wrench, base axes; removed by zero_ft_sensor",
    )
    # the cell's force errors (ur_surface_sim.force_errors); 0: off
    bias_drift: float = spec(
        0.0, "N/s", "force bias drift rate after zeroing (direction from the seed)",
        min=0.0, max=10.0,
    )
    payload_mass_error: float = spec(
        0.0, "kg", "actual minus configured payload mass: gravity leaks as the tool tilts",
        min=-10.0, max=10.0,
    )
    payload_cog_error: tuple[float, ...] = spec(
        (0.0, 0.0, 0.0), "m", "actual minus configured payload centre of gravity (3,), flange"
    )
    filter_time_constant: float = spec(
        0.0, "s", "first-order low-pass of the F/T reading (0: none)", min=0.0, max=1.0
    )
    tool_mass: float = spec(
        0.0, "kg", "tool mass beyond the sensor: its inertial force -m a is in the reading",
        min=0.0, max=50.0,
    )

    def __post_init__(self) -> None:
        _check_length("bias", self.bias, 6)
        _check_length("payload_cog_error", self.payload_cog_error, 3)


# --- surfaces and robots --------------------------------------------------------------------

SURFACE_KINDS = ("plane", "sphere", "cylinder")


@dataclass(frozen=True)
class SurfaceParams:
    """One rigid surface (:mod:`ur_surface_sim.surfaces`), in its own local frame:

    - ``plane``: the plane z = 0, outward normal +z, a rectangle of ``half_extent_x/y``;
    - ``sphere``: centred at the origin, ``radius``, outward normal radial;
    - ``cylinder``: axis = local z through the origin, ``radius``, ``half_length`` along z.

    ``pose`` places the local frame in the world frame when ``carried_by`` is None, or in the
    carrying robot's flange frame when ``carried_by`` names a robot (it then moves with that
    robot's flange; the pose is independent of the robot's TCP setting).
    """

    kind: str = spec("plane", "", "surface shape", choices=SURFACE_KINDS)
    pose: tuple[float, ...] = spec(
        (0.01, 0.0, 0.2, 0.0, _PI / 2, 0.0),
        "m, rad",
        "surface frame (6,) UR pose, in world or in the carrier's flange frame",
    )
    carried_by: str | None = spec(
        "plate", "", "name of the robot carrying the surface, or null (static)"
    )
    radius: float = spec(0.3, "m", "sphere / cylinder radius", min=1e-3, max=100.0)
    half_extent_x: float = spec(0.25, "m", "plane half size along local x", min=1e-3, max=100.0)
    half_extent_y: float = spec(0.25, "m", "plane half size along local y", min=1e-3, max=100.0)
    half_length: float = spec(0.5, "m", "cylinder half length along its axis", min=1e-3, max=100.0)

    def __post_init__(self) -> None:
        _check_length("pose", self.pose, 6)


@dataclass(frozen=True)
class RobotParams:
    """One simulated UR arm placed in the world."""

    name: str = spec("follower", "", "robot name")
    base_pose_world: tuple[float, ...] = spec(
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), "m, rad", "robot base frame in the world (6,)"
    )
    q_init: tuple[float, ...] | None = spec(
        None,
        "rad",
        "joint positions at start (6,); also selects the IK branch that is tracked; null: the "
        "home pose (the tool flange where the paper's UR5e has it, pointing down) on this arm",
    )
    tcp_offset_flange: tuple[float, ...] = spec(
        (0.0, 0.0, 0.1, 0.0, 0.0, 0.0), "m, rad", "TCP in the flange frame at start (6,)"
    )
    tool_tip_flange: tuple[float, ...] = spec(
        (0.0, 0.0, 0.1),
        "m",
        "contact point of the tool in the flange frame (3,); the TCP need not coincide",
    )
    model: str | None = spec(
        None, "", "arm model (UR's DH table, joint and speed limits); null: robot.model",
        choices=MODEL_NAMES,
    )

    def __post_init__(self) -> None:
        for name, n in (("base_pose_world", 6), ("q_init", 6), ("tcp_offset_flange", 6),
                        ("tool_tip_flange", 3)):
            if getattr(self, name) is not None:
                _check_length(name, getattr(self, name), n)


#: The follower's home on the paper's UR5e: tool flange at (0.45, 0, 0.35) in its base frame,
#: pointing down (the tool tip 50 mm above the plate centre). A robot with ``q_init: null``
#: starts with its flange at this pose (inverse kinematics on its own model, on this branch).
HOME_MODEL = "ur5e"
HOME_Q = (2.84086, -1.65957, 2.0143, -1.92553, -1.5708, -1.87153)

# Default follower: base at the world origin, tool pointing down, tool tip 50 mm above the
# plate centre (world (0.45, 0, 0.25)); its model and joints follow robot.model.
FOLLOWER_DEFAULT = RobotParams(
    name="follower",
    base_pose_world=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    q_init=None,
    tcp_offset_flange=(0.0, 0.0, 0.1, 0.0, 0.0, 0.0),
    tool_tip_flange=(0.0, 0.0, 0.1),
)

# Default plate robot (a UR5e, as in the paper): base at world (1.15, 0, 0) facing the follower
# (yaw pi); flange horizontal at world (0.65, 0, 0.19), pointing at the follower; the plate
# surface is 0.2 m in front of the flange (centre at world (0.45, 0, 0.2), normal +z); its TCP is
# the plate centre (1 cm under the surface), the pivot of the plate motion.
PLATE_ROBOT_DEFAULT = RobotParams(
    name="plate",
    base_pose_world=(1.15, 0.0, 0.0, 0.0, 0.0, _PI),
    q_init=(2.8022, -1.31594, 2.12596, -0.81003, 1.2314, 1.5708),
    tcp_offset_flange=(0.0, 0.0, 0.2, 0.0, 0.0, 0.0),
    tool_tip_flange=(0.0, 0.0, 0.0),
    model="ur5e",
)


def resolved_robot(r: RobotParams, plant: PlantParams, model: str = DEFAULT_MODEL) -> RobotParams:
    """``r`` with its ``model`` (``model`` where null) and its start joints (the home where
    null) filled in, the joints checked against the limits; ValueError ``robots: ...``."""
    name = r.model or model
    q_min, q_max, _ = plant.limits(name)
    if r.q_init is not None:
        q = r.q_init
    else:
        from ur_surface_sim.kinematics import home_joints

        q = home_joints(name)
    for j, v in enumerate(q):
        if not q_min[j] <= v <= q_max[j]:
            raise ValueError(
                f"robots: q_init[{j}] of {r.name!r} is {v}, outside the joint limits "
                f"plant.q_min/q_max [{q_min[j]}, {q_max[j]}]"
            )
    if name == r.model and q is r.q_init:
        return r
    return replace(r, model=name, q_init=tuple(q))


# --- fault schedule -------------------------------------------------------------------------

#: Fault kinds understood by :mod:`ur_surface_sim.faults`.
FAULT_KINDS = (
    "protective_stop",  # safety: protective stop at t (latched until unlocked)
    "emergency_stop",  # safety: robot e-stop at t (power off, latched)
    "safeguard_stop",  # safety: safeguard stop for `duration` (0: latched)
    "program_stopped",  # the control script stops at t (runtime_state STOPPED)
    "connection_lost",  # the link drops at t: reads raise ConnectionLostError
    "timestamp_stall",  # the reported timestamp stops advancing for `duration`
    "nan",  # `signal` component `axis` (-1: all) reads NaN for `duration`
    "inf",  # ... reads +inf for `duration`
    "spike",  # ... gets `magnitude` added for `duration`
    "delay",  # state packages arrive `magnitude` seconds late for `duration`
    "freeze",  # `signal` component `axis` (-1: all) holds its value for `duration` (0: latched)
    "speed_slider",  # the teach pendant's speed slider moves to `magnitude` (0..1) at t
    "push",  # a hand pushes the tool: `magnitude` N along flange axis `axis` (0..2), `duration`
)

FAULT_SIGNALS = ("force", "speed", "pose", "q", "qd")


@dataclass(frozen=True)
class FaultParams:
    """One injected fault. Times are world time [s] since the world started."""

    kind: str = spec("protective_stop", "", "fault kind", choices=FAULT_KINDS)
    robot: str = spec("follower", "", "robot it hits")
    t: float = spec(1.0, "s", "world time at which the fault starts", min=0.0, max=1e7)
    duration: float = spec(
        0.0,
        "s",
        "how long it lasts; 0 = one sample for nan/inf/spike, latched for every other kind",
        min=0.0,
        max=1e7,
    )
    signal: str = spec("force", "", "corrupted signal (nan/inf/spike)", choices=FAULT_SIGNALS)
    axis: int = spec(-1, "", "component index 0..5 of the signal, -1 for all", min=-1, max=5)
    magnitude: float = spec(
        0.0, "SI", "spike size (signal units) or package delay [s]", min=-1e6, max=1e6
    )


# --- the root of the sim: section -----------------------------------------------------------


@dataclass(frozen=True)
class SimConfig:
    """The ``sim:`` section: world, plant, contact, sensor and injected faults."""

    seed: int = spec(
        0, "", "seed of every random stream of the world (F/T noise)", min=0, max=2**63 - 1
    )
    plant: PlantParams = field(default_factory=PlantParams, metadata={"doc": "servo plant"})
    contact: ContactParams = field(default_factory=ContactParams, metadata={"doc": "contact"})
    ft: FtParams = field(default_factory=FtParams, metadata={"doc": "F/T sensor"})
    surface: SurfaceParams = field(default_factory=SurfaceParams, metadata={"doc": "surface"})
    robots: tuple[RobotParams, ...] = spec(
        (FOLLOWER_DEFAULT, PLATE_ROBOT_DEFAULT), "", "simulated arms; names must be unique"
    )
    faults: tuple[FaultParams, ...] = spec((), "", "injected fault schedule")
    paced: bool = spec(False, "", "advance the world in real time (else as fast as possible)")

    def __post_init__(self) -> None:
        names = [r.name for r in self.robots]
        if len(set(names)) != len(names):
            raise ValueError(f"robots: robot names must be unique, got {names}")
        if self.surface.carried_by is not None and self.surface.carried_by not in names:
            raise ValueError(
                f"surface.carried_by: expected null or one of {names}, "
                f"got {self.surface.carried_by!r}"
            )
        for i, f in enumerate(self.faults):
            if f.robot not in names:
                raise ValueError(f"faults[{i}].robot: expected one of {names}, got {f.robot!r}")
        self.with_models()  # start joints within the limits (robot.model's: Config binds it)

    def with_models(self, model: str = DEFAULT_MODEL) -> SimConfig:
        """This section with every robot's model (``model``, the configured ``robot.model``,
        where null) and start joints filled in (:func:`resolved_robot`); ValueError
        ``robots: ...`` when a robot's start joints are outside its limits or its model does
        not reach the home pose."""
        robots = tuple(resolved_robot(r, self.plant, model) for r in self.robots)
        if all(a is b for a, b in zip(robots, self.robots, strict=True)):
            return self
        return replace(self, robots=robots)

    def robot(self, name: str) -> RobotParams:
        """The robot called ``name``; KeyError naming the known ones otherwise."""
        for r in self.robots:
            if r.name == name:
                return r
        raise KeyError(f"no robot {name!r} in sim.robots (have {[r.name for r in self.robots]})")
