"""The config's sections: frozen dataclasses with defaults, units and bounds (one per YAML key).

Root sections of :class:`Config`: ``robot``, ``estimator``, ``controller``, ``task``, ``limits``
(:class:`ur_surface.safety.LimitsConfig`), ``log``, ``plate``
(:class:`ur_surface.plate.PlateMotionConfig`) and ``sim``, a section provided by the installed
simulator (:class:`ur_surface_sim.params.SimConfig`, resolved through
:mod:`ur_surface.config.extensions`: the core never imports the simulator). Leaf fields are
declared with :func:`ur_surface.fields.spec` (unit, doc, bounds). ``config/paper.yaml`` holds the
paper's values (Tables I and II, Sec. V) with units and frames.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Literal

from ur_surface.config.extensions import extension_default
from ur_surface.drivers.base import ServoSettings
from ur_surface.fields import spec
from ur_surface.plate import PlateMotionConfig
from ur_surface.safety import LimitsConfig

__all__ = [
    "ESTIMATOR_NAMES",
    "ESTIMATOR_TABLES",
    "AxisGains",
    "CircleParams",
    "Config",
    "ControllerConfig",
    "CsvPathParams",
    "EstimatorConfig",
    "FusionParams",
    "IALParams",
    "LimitsConfig",
    "LogConfig",
    "PathConfig",
    "PlateMotionConfig",
    "RGDNParams",
    "RGDParams",
    "RGDREParams",
    "RealtimeConfig",
    "RobotConfig",
    "TaskConfig",
]



@dataclass(frozen=True)
class RealtimeConfig:
    """Real-time scheduling requested for the follow phase (tried, never required)."""

    priority: int = spec(
        80, "-", "SCHED_FIFO priority while servoing (0: do not ask)", min=0, max=99
    )
    cpu: int | None = spec(
        None, "-", "pin the servo thread to this CPU (-1: the last one; null: do not pin)", min=-1
    )


@dataclass(frozen=True)
class RobotConfig:
    """The follower arm and its servoL stream (``drivers.base.ServoSettings``)."""

    ip: str = spec("192.168.1.100", "-", "controller IP address (overridden by --robot-ip)")
    frequency: Literal[500, 125] = spec(500, "Hz", "control rate: 500 e-series, 125 CB3")
    lookahead_time: float = spec(0.1, "s", "servoL lookahead time", min=0.03, max=0.2)
    gain: float = spec(300.0, "-", "servoL proportional gain", min=100.0, max=2000.0)
    watchdog_min_frequency: float = spec(
        10.0,
        "Hz",
        "robot-side watchdog: the arm stops if not kicked this often",
        min=1.0,
        max=500.0,
    )
    tcp_offset_flange: tuple[float, float, float, float, float, float] = spec(
        (0.0, 0.0, 0.1, 0.0, 0.0, 0.0), "m, rad", "TCP in the flange frame (pos + rotvec)"
    )
    force_sign: Literal[1, -1] = spec(
        1, "-", "maps the driver's tcp_force_base to the wrench the environment exerts on the tool"
    )
    deadline_tolerance: float = spec(
        0.1, "-", "a host period above (1 + this) x nominal is a deadline miss", gt=0.0, max=10.0
    )
    model: Literal["ur3e", "ur5e", "ur10e", "ur16e", "ur20", "ur30"] = spec(
        "ur5e", "-", "arm model: UR's DH table for the reach checks (ur_surface.kinematics)"
    )
    payload_mass: float | None = spec(
        None, "kg", "tool mass sent with setPayload at connect (null: keep the robot's)",
        min=0.0, max=50.0,
    )
    payload_cog_flange: tuple[float, float, float] = spec(
        (0.0, 0.0, 0.0), "m", "tool centre of gravity in the flange frame (with payload_mass)"
    )
    speed_scaling_action: Literal["fault", "warn"] = spec(
        "fault", "-", "speed_scaling below 1 while following (speed slider, reduced mode): "
        "stop the run (fault) or log a warning (warn)"
    )
    realtime: RealtimeConfig = field(
        default_factory=RealtimeConfig, metadata={"doc": "real-time scheduling of the servo loop"}
    )

    def servo_settings(self) -> ServoSettings:
        """The run's servoL settings for the driver."""
        return ServoSettings(
            frequency=float(self.frequency),
            lookahead_time=self.lookahead_time,
            gain=self.gain,
            watchdog_min_frequency=self.watchdog_min_frequency,
        )


@dataclass(frozen=True)
class IALParams:
    """Integral adaptive law, eq. 4-5 (Table I)."""

    gamma: float = spec(1.0, "-", "adaptation gain gamma (eq. 4)", gt=0.0)
    beta: float = spec(0.8, "1/s", "forgetting rate beta of L (eq. 5)", gt=0.0)


@dataclass(frozen=True)
class RGDParams:
    """Riemannian gradient descent, eq. 7-11 (Table I)."""

    gamma: float = spec(250.0, "s/m^2", "step gain gamma (eq. 10)", gt=0.0)


@dataclass(frozen=True)
class RGDREParams:
    """RGD with Kreisselmeier regressor extension, eq. 12-15 (Table I)."""

    gamma: float = spec(1.0e6, "-", "step gain gamma (eq. 10 on the cost eq. 14)", gt=0.0)
    a: float = spec(5.0, "1/s", "Kreisselmeier filter coefficient a", gt=0.0)


@dataclass(frozen=True)
class RGDNParams:
    """Speed-normalised RGD (not in the paper; ``ur_surface.estimators.rgd_n``)."""

    gamma: float = spec(
        10.0, "1/s", "convergence rate gamma (error decays at about gamma/2)", gt=0.0
    )
    v_min: float = spec(0.005, "m/s", "speed below which the update fades out", gt=0.0)


@dataclass(frozen=True)
class FusionParams:
    """Force-velocity fusion (not in the paper; ``ur_surface.estimators.fusion``)."""

    gamma: float = spec(20.0, "1/s", "rate: the error decays at gamma where the force dominates",
                        gt=0.0)
    friction: float = spec(0.05, "-", "Coulomb friction coefficient of tool on surface "
                           "(measure it: ur-surface identify)", min=0.0, max=2.0)
    friction_rate: float = spec(0.0, "1/s", "online friction learning rate, static parts only "
                                "(0: off)", min=0.0)
    tool_mass: float = spec(0.0, "kg", "mass beyond the F/T sensor: its inertial force is "
                            "removed (0: not)", min=0.0)
    force_min: float = spec(1.0, "N", "below this normal force the estimate is held", gt=0.0)
    force_band: float = spec(3.0, "N", "the force's weight ramps in over this band", gt=0.0)
    force_noise: float = spec(0.3, "N", "F/T noise: force direction uncertainty force_noise/f_n",
                              gt=0.0)
    surface_speed: float = spec(0.01, "m/s", "how fast the part may move along its normal",
                                gt=0.0)
    slip_speed: float = spec(0.002, "m/s", "below this slip speed the slip direction fades out",
                             gt=0.0)
    disagreement_time: float = spec(2.0, "s", "time constant of the force/velocity "
                                    "disagreement monitor", gt=0.0)
    distrust: float = spec(10.0, "-", "how strongly a disagreement lowers the force's weight",
                           gt=0.0)
    rate_gain: float = spec(0.0, "1/s^2", "integral gain of the normal's turn rate (a "
                            "rotating part; 0: off)", min=0.0)
    rate_memory: float = spec(2.0, "s", "the learned turn rate is forgotten over this time",
                              gt=0.0)
    curvature_gain: float = spec(3.0, "1/s^2", "learning gain of the surface's curvature (the "
                                 "normal turns with the slip; 0: off)", min=0.0)
    curvature_speed: float = spec(0.02, "m/s", "curvature is learned at a reduced rate below "
                                  "this slip speed", gt=0.0)
    curvature_memory: float = spec(10.0, "s", "the learned curvature is forgotten over this "
                                   "time", gt=0.0)
    bias_rate: float = spec(0.2, "1/s", "learning rate of the force bias from the velocity "
                            "where the tool slides fast (0: off)", min=0.0)
    fixed_part: bool = spec(False, "-", "the part does not move (clamped): the force errors "
                            "are learned from slow sliding too (bias_speed 0.01, payload_rate "
                            "100, contact compliance learned)")
    bias_speed: float | None = spec(None, "m/s", "slip speed at which the force bias is learned "
                                    "at half its rate (null: 0.2, or 0.01 with fixed_part)",
                                    gt=0.0)
    payload_rate: float | None = spec(None, "-", "learning gain of a payload mass error beside "
                                      "the force bias (null: 0 = off, or 100 with fixed_part)",
                                      min=0.0)


#: estimator name (``make_estimator``) -> field of :class:`EstimatorConfig` holding its table
ESTIMATOR_TABLES = {"ial": "ial", "rgd": "rgd", "rgd-re": "rgd_re", "rgd-n": "rgd_n",
                    "fusion": "fusion"}
ESTIMATOR_NAMES = tuple(ESTIMATOR_TABLES)


@dataclass(frozen=True)
class EstimatorConfig:
    """The normal estimator (selected by ``name``) and each one's parameter table."""

    name: Literal["ial", "rgd", "rgd-re", "rgd-n", "fusion"] = spec(
        "rgd", "-", "estimator used by the run"
    )
    ial: IALParams = field(
        default_factory=IALParams, metadata={"doc": "integral adaptive law (eq. 4-5)"}
    )
    rgd: RGDParams = field(
        default_factory=RGDParams, metadata={"doc": "Riemannian gradient descent (eq. 10)"}
    )
    rgd_re: RGDREParams = field(
        default_factory=RGDREParams, metadata={"doc": "RGD with regressor extension (eq. 12-15)"}
    )
    rgd_n: RGDNParams = field(
        default_factory=RGDNParams, metadata={"doc": "speed-normalised RGD (not in the paper)"}
    )
    fusion: FusionParams = field(
        default_factory=FusionParams,
        metadata={"doc": "force-velocity fusion (not in the paper)"},
    )

    def params(self) -> dict[str, float]:
        """The selected estimator's parameters, as keyword arguments of ``make_estimator``."""
        return dataclasses.asdict(getattr(self, ESTIMATOR_TABLES[self.name]))


#: largest admittance gain accepted (N/m, Ns/m, kg and their rotational units): far beyond any
#: tool on a UR (Table II: 270 N/m, 500 Ns/m, 2.5 kg); above it the admittance is a position
#: controller, and values like 1e300 overflow its step (the run would fault after connecting)
GAIN_MAX = 1.0e6


@dataclass(frozen=True)
class AxisGains:
    """Admittance gains in the free (tangent) and contact (normal) subspaces (Algorithm 2)."""

    k_free: float = spec(270.0, "N/m | Nm/rad", "stiffness in the free subspace", min=0.0,
                          max=GAIN_MAX)
    k_contact: float = spec(0.0, "N/m | Nm/rad", "stiffness along the normal", min=0.0,
                             max=GAIN_MAX)
    d_free: float = spec(500.0, "Ns/m | Nms/rad", "damping in the free subspace", min=0.0,
                          max=GAIN_MAX)
    d_contact: float = spec(225.0, "Ns/m | Nms/rad", "damping along the normal", min=0.0,
                             max=GAIN_MAX)
    m_free: float = spec(2.5, "kg | kg m^2", "virtual mass (inertia) in the free subspace",
                          min=0.0, max=GAIN_MAX)
    m_contact: float = spec(2.5, "kg | kg m^2", "virtual mass (inertia) along the normal",
                             min=0.0, max=GAIN_MAX)

    def __post_init__(self) -> None:
        # M = m_free (I - n n^T) + m_contact n n^T has eigenvalues (m_free, m_free, m_contact).
        for what, free, contact in (
            ("M", self.m_free, self.m_contact),
            ("D", self.d_free, self.d_contact),
        ):
            if not (free > 0.0 and contact > 0.0):
                raise ValueError(
                    f"{what} = {what.lower()}_free (I - n n^T) + {what.lower()}_contact n n^T "
                    f"must be positive definite: expected {what.lower()}_free > 0 and "
                    f"{what.lower()}_contact > 0, got {free} and {contact}"
                )


_POSITION_GAINS = AxisGains(270.0, 0.0, 500.0, 225.0, 2.5, 2.5)  # Table II, position
_ORIENTATION_GAINS = AxisGains(50.0, 50.0, 150.0, 100.0, 0.25, 0.25)  # Table II, orientation


@dataclass(frozen=True)
class ControllerConfig:
    """The adaptive admittance controller (eq. 16, Algorithms 1-2, Table II)."""

    position: AxisGains = field(
        default=_POSITION_GAINS, metadata={"doc": "position admittance M_p, D_p, K_p (Table II)"}
    )
    orientation: AxisGains = field(
        default=_ORIENTATION_GAINS,
        metadata={"doc": "orientation admittance M_o, D_o, K_o (Table II)"},
    )
    desired_force: float = spec(
        10.0, "N", "force the tool applies into the surface, f_d = -desired_force * n_hat", gt=0.0
    )
    contact_offset_tcp: tuple[float, float, float] = spec(
        (0.0, 0.0, 0.0), "m", "contact point e_r in the TCP frame (eq. 2); 0 when TCP = tool tip"
    )
    dt_clamp: tuple[float, float] = spec(
        (0.5, 2.0), "-", "measured period used as dt, clamped to these multiples of nominal", gt=0.0
    )
    feedforward_time: float | None = spec(
        None, "s", "lead of the path ahead of servoL's lag (null: robot.lookahead_time + "
        "2 / robot.gain; 0: off); docs/feedforward-identify.md", min=0.0, max=1.0,
    )
    feedforward_ramp: float = spec(
        0.5, "s", "the lead ramps in after the path starts and out before it ends", min=0.0,
        max=10.0,
    )
    feedforward_tangent_plane: bool = spec(
        True, "-", "also take the path's reference into the estimated tangent plane at the "
        "contact point",
    )
    stability_check: bool = spec(
        True, "-", "at the end of the approach, stop (CONTACT_UNSTABLE) if d_contact leaves no "
        "phase margin for the force-vs-travel slope and the servo delay",
    )

    def __post_init__(self) -> None:
        lo, hi = self.dt_clamp
        if not lo <= 1.0 <= hi:
            raise ValueError(f"dt_clamp: expected lo <= 1 <= hi, got ({lo}, {hi})")


@dataclass(frozen=True)
class CircleParams:
    """The paper's circle (Sec. V) in the start tool's xy plane, starting at the contact point."""

    radius: float = spec(0.05, "m", "circle radius (paper: 50 mm)", gt=0.0, max=1.0)
    frequency: float = spec(0.05, "Hz", "revolutions per second (paper: 0.05 Hz)", gt=0.0, max=5.0)
    ramp_time: float = spec(
        2.0, "s", "angular speed ramps smoothly from 0 to 2 pi frequency over this time", min=0.0
    )
    direction: Literal[1, -1] = spec(1, "-", "+1 counter-clockwise about the start tool z, -1 cw")


@dataclass(frozen=True)
class CsvPathParams:
    """A path read from a CSV file with the columns t, x, y, z, rx, ry, rz (header optional)."""

    file: str | None = spec(None, "-", "CSV file (relative: to the config file's directory)")
    frame: Literal["start_tool", "base"] = spec(
        "start_tool", "-", "poses relative to the contact pose (start tool frame) or absolute"
    )


@dataclass(frozen=True)
class PathConfig:
    """The desired path followed on the surface."""

    kind: Literal["circle", "csv"] = spec("circle", "-", "path type")
    circle: CircleParams = field(
        default_factory=CircleParams, metadata={"doc": "circle parameters"}
    )
    csv: CsvPathParams = field(
        default_factory=CsvPathParams, metadata={"doc": "CSV path parameters"}
    )

    def __post_init__(self) -> None:
        if self.kind == "csv" and not self.csv.file:
            raise ValueError("csv.file: expected a file name when kind is 'csv'")


@dataclass(frozen=True)
class TaskConfig:
    """The run's phases: move to start, zero F/T, approach, follow, retract."""

    start_pose_base: tuple[float, float, float, float, float, float] = spec(
        (0.45, 0.0, 0.23, 3.14159265, 0.0, 0.0),
        "m, rad",
        "start pose above the surface (base frame, TCP, pos + rotvec); tool z points at it",
    )
    move_speed: float = spec(0.1, "m/s", "moveL speed to the start pose", gt=0.0, max=1.0)
    move_acceleration: float = spec(0.5, "m/s^2", "moveL acceleration", gt=0.0, max=5.0)
    zero_ft_rest: float = spec(
        0.2, "s", "at rest after the move, before the F/T sensor is zeroed (the move's "
        "deceleration and ringing leave the reading)", min=0.0, max=5.0
    )
    approach_speed: float = spec(
        0.01, "m/s", "approach speed along the tool z axis", gt=0.0, max=0.1
    )
    approach_max_distance: float = spec(
        0.1, "m", "no contact within this distance: fault", gt=0.0, max=1.0
    )
    contact_force_threshold: float = spec(
        2.0, "N", "contact detected when the force along the tool z reaches this", gt=0.0
    )
    contact_confirm_ticks: int = spec(
        3, "ticks", "the threshold must hold this many ticks in a row (F/T noise)", min=1, max=100
    )
    settle_duration: float = spec(
        1.0, "s", "in contact at the path start before the path moves (force settles)", min=0.0
    )
    follow_duration: float = spec(60.0, "s", "time on the path (paper: 60 s)", gt=0.0)
    contact_lost_time: float = spec(
        0.5, "s", "force along n_hat below half the threshold this long: fault (0: off)", min=0.0
    )
    retract_distance: float = spec(0.05, "m", "retract along the outward normal", min=0.0, max=0.5)
    retract_speed: float = spec(0.02, "m/s", "retract speed", gt=0.0, max=0.25)
    path: PathConfig = field(default_factory=PathConfig, metadata={"doc": "the desired path"})


@dataclass(frozen=True)
class LogConfig:
    """Where the run's log goes (format: :mod:`ur_surface.log`)."""

    directory: str = spec("logs", "-", "log directory (created; relative to the working directory)")
    name: str | None = spec(None, "-", "file stem; null: <UTC time>_<estimator>")
    ring_rows: int = spec(
        16384, "rows", "in-memory ring between the loop and the writer thread", min=256
    )
    flush_interval: float = spec(
        0.2, "s", "the writer appends to the journal this often", gt=0.0, max=10.0
    )


@dataclass(frozen=True)
class Config:
    """The whole configuration of a run (``config/paper.yaml``)."""

    robot: RobotConfig = field(
        default_factory=RobotConfig, metadata={"doc": "the follower arm and servoL"}
    )
    estimator: EstimatorConfig = field(
        default_factory=EstimatorConfig, metadata={"doc": "surface-normal estimator"}
    )
    controller: ControllerConfig = field(
        default_factory=ControllerConfig, metadata={"doc": "adaptive admittance controller"}
    )
    task: TaskConfig = field(default_factory=TaskConfig, metadata={"doc": "phases and path"})
    limits: LimitsConfig = field(
        default_factory=LimitsConfig, metadata={"doc": "safety limits (ur_surface.safety)"}
    )
    log: LogConfig = field(default_factory=LogConfig, metadata={"doc": "run log"})
    plate: PlateMotionConfig = field(
        default_factory=PlateMotionConfig, metadata={"doc": "plate robot motion (ur_surface.plate)"}
    )
    sim: Any = field(
        default=None,
        metadata={"doc": "simulated world (ur_surface_sim.params)", "extension": "sim"},
    )

    def __post_init__(self) -> None:
        if self.sim is None:  # the provider's defaults (None if no package provides it)
            object.__setattr__(self, "sim", extension_default("sim"))
        bind = getattr(self.sim, "with_models", None)  # the simulated arm is robot.model
        if bind is not None:
            try:
                object.__setattr__(self, "sim", bind(self.robot.model))
            except ValueError as exc:
                raise ValueError(f"sim.{exc}") from None
        if self.task.contact_force_threshold >= self.controller.desired_force:
            raise ValueError(
                "task.contact_force_threshold: expected less than controller.desired_force "
                f"({self.controller.desired_force} N), got {self.task.contact_force_threshold}"
            )
        if self.controller.desired_force >= self.limits.force_soft:
            # the loop would back off from the force it is asked to apply, and cycle
            raise ValueError(
                "controller.desired_force: expected less than limits.force_soft "
                f"({self.limits.force_soft} N), got {self.controller.desired_force}"
            )
