"""Tests of ur_surface.plate: the plate robot's motion law and its runner."""

from __future__ import annotations

import math
import os
import signal

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ur_surface.drivers.base import Driver, RobotState, SafetyBit, ServoSettings
from ur_surface.log import flat_names
from ur_surface.plate import (
    PLATE_LOG_COLUMNS,
    PLATE_ROW_WIDTH,
    PlateMotion,
    PlateMotionConfig,
    PlateRunner,
    PlateStatus,
    smoothstep5,
)

START = np.array([0.6, -0.1, 0.3, 0.3, -2.0, 0.4])


def _motion(**kw) -> PlateMotion:
    return PlateMotion(PlateMotionConfig(**kw), START)


# --- configuration --------------------------------------------------------------------------


def test_defaults_are_the_papers_sinusoid():
    cfg = PlateMotionConfig()
    assert cfg.amplitude == pytest.approx(math.pi / 12)
    assert cfg.frequency == pytest.approx(1 / (4 * math.pi))


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"amplitude": -0.1}, "plate.amplitude"),
        ({"frequency": math.nan}, "plate.frequency"),
        ({"axis_tcp": (0.0, 0.0, 0.0)}, "plate.axis_tcp"),
        ({"normal_tcp": (0.0, 0.0)}, "plate.normal_tcp"),
        ({"axis_tcp": (2.0, 0.0, 0.0), "normal_tcp": (1.0, 0.0, 0.0)}, "parallel"),
        ({"ramp_in": 40.0, "ramp_out": 40.0, "duration": 60.0}, "exceed"),
    ],
)
def test_bad_config_is_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        PlateMotionConfig(**kw)


def test_config_parses_through_the_generic_parser():
    from ur_surface import config
    cfg = config.parse_section(PlateMotionConfig, {"amplitude": 0.1, "axis_tcp": [0, 0, 1]})
    assert cfg.amplitude == 0.1
    assert cfg.axis_tcp == (0.0, 0.0, 1.0)
    with pytest.raises(config.ConfigError, match=r"plate\.ramp_in"):
        config.parse_section(PlateMotionConfig, {"ramp_in": -1.0}, key="plate")


# --- motion law -----------------------------------------------------------------------------


def test_smoothstep_is_c2_at_both_ends():
    h = 1e-4
    for s0 in (0.0, 1.0):
        d1 = (smoothstep5(s0 + h) - smoothstep5(s0 - h)) / (2 * h)
        d2 = (smoothstep5(s0 + h) - 2 * smoothstep5(s0) + smoothstep5(s0 - h)) / h**2
        assert abs(d1) < 1e-6
        assert abs(d2) < 1e-3
    assert smoothstep5(0.5) == pytest.approx(0.5)


def test_angle_is_the_sinusoid_on_the_plateau():
    m = _motion(ramp_in=2.0, ramp_out=2.0, duration=60.0)
    for t in np.linspace(2.0, 58.0, 57):
        assert m.angle(t) == pytest.approx(math.pi / 12 * math.sin(0.5 * t), abs=1e-12)


@pytest.mark.parametrize("phase", [1.0, -2.5])
def test_phase_shifts_the_sinusoid_and_the_motion_still_starts_at_rest(phase):
    m = _motion(ramp_in=2.0, ramp_out=2.0, duration=60.0, phase=phase)
    for t in np.linspace(2.0, 58.0, 57):
        assert m.angle(t) == pytest.approx(math.pi / 12 * math.sin(0.5 * t + phase), abs=1e-12)
    assert m.angle(0.0) == 0.0 and abs(m.angle(1e-3)) < 1e-9  # the ramp: no jump at the start


def test_angle_starts_and_ends_at_rest_and_is_smooth():
    m = _motion(ramp_in=3.0, ramp_out=3.0, duration=30.0)
    dt = 1e-3
    t = np.arange(-0.5, 30.5, dt)
    theta = np.array([m.angle(x) for x in t])
    vel = np.gradient(theta, dt)
    acc = np.gradient(vel, dt)
    assert theta[0] == 0.0 and theta[-1] == 0.0
    # no jump in angle, velocity or acceleration anywhere (C2): bounded finite differences
    assert np.max(np.abs(np.diff(theta))) < 2e-4
    assert np.max(np.abs(np.diff(acc))) < 5e-3
    assert np.max(np.abs(theta)) <= math.pi / 12 + 1e-12


def test_pose_rotates_about_the_pivot_and_normal_follows():
    pivot = (0.02, -0.03, 0.2)
    m = _motion(pivot_tcp=pivot, axis_tcp=(0.0, 1.0, 0.0), normal_tcp=(1.0, 0.0, 0.0))
    R0 = Rotation.from_rotvec(START[3:])
    pivot_base = START[:3] + R0.apply(pivot)
    for t in (0.0, 1.3, 3.0, 7.7, 20.0):
        pose = m.pose(t)
        R = Rotation.from_rotvec(pose[3:])
        # the pivot point is fixed in the base frame
        np.testing.assert_allclose(pose[:3] + R.apply(pivot), pivot_base, atol=1e-12)
        # the normal is the tool's +x and tilted from the start by |theta| about the axis
        n = m.normal(t)
        np.testing.assert_allclose(n, R.apply([1.0, 0.0, 0.0]), atol=1e-12)
        n0 = R0.apply([1.0, 0.0, 0.0])
        assert math.acos(np.clip(n @ n0, -1, 1)) == pytest.approx(abs(m.angle(t)), abs=1e-7)
        assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-12)


def test_pose_at_start_and_end_is_the_start_pose():
    m = _motion(duration=20.0)
    for t in (0.0, 20.0, 25.0):
        pose = m.pose(t)
        np.testing.assert_allclose(pose[:3], START[:3], atol=1e-12)
        R = Rotation.from_rotvec(pose[3:]) * Rotation.from_rotvec(START[3:]).inv()
        assert R.magnitude() < 1e-12


def test_rotation_vector_has_no_flip_near_pi():
    start = np.array([0.5, 0.0, 0.3, math.pi, 0.0, 0.0])  # tool down: rotvec magnitude pi
    m = PlateMotion(PlateMotionConfig(axis_tcp=(1.0, 0.0, 0.0), normal_tcp=(0, 0, 1)), start)
    rv = np.array([m.pose(t)[3:] for t in np.arange(0.0, 20.0, 0.002)])
    assert np.max(np.linalg.norm(np.diff(rv, axis=0), axis=1)) < 1e-3


# --- runner -----------------------------------------------------------------------------------


class RecordingDriver(Driver):
    """A test double at the Driver boundary: follows targets exactly, records every call."""

    def __init__(self, refuse_at: int | None = None, fault_at: int | None = None) -> None:
        super().__init__(ServoSettings(frequency=500.0))
        self.pose = START.copy()
        self.time = 0.0
        self.calls: list[str] = []
        self.targets: list[np.ndarray] = []
        self.refuse_at = refuse_at
        self.fault_at = fault_at

    def _read_state(self, out: RobotState) -> None:
        self.calls.append("read")
        out.timestamp = self.time
        out.tcp_pose_base[:] = self.pose
        if self.fault_at is not None and len(self.targets) >= self.fault_at:
            out.safety_status_bits = int(SafetyBit.PROTECTIVE_STOP)

    def _servo_l(self, target_pose_base: np.ndarray) -> bool:
        self.calls.append("servo_l")
        if self.refuse_at is not None and len(self.targets) >= self.refuse_at:
            return False
        self.targets.append(target_pose_base.copy())
        self.pose[:] = target_pose_base
        self.time += self.servo.period
        return True

    def _servo_stop(self, deceleration: float) -> None:
        self.calls.append("servo_stop")

    def _move_l(self, pose_base, speed, acceleration) -> bool:
        return True

    def _zero_ft_sensor(self) -> None:
        pass

    def _set_tcp(self, tcp_offset_flange) -> None:
        pass

    def _kick_watchdog(self) -> None:
        pass

    def _stop_script(self) -> None:
        self.calls.append("stop_script")

    def _disconnect(self) -> None:
        self.calls.append("disconnect")

    def _wait_period(self, t_start: float) -> None:  # unpaced for the tests
        pass


class Rows:
    """A RowSink keeping every committed row."""

    def __init__(self) -> None:
        self.row = np.full(PLATE_ROW_WIDTH, np.nan)
        self.rows: list[np.ndarray] = []

    def commit(self) -> bool:
        self.rows.append(self.row.copy())
        return True


def _short_cfg(**kw) -> PlateMotionConfig:
    base = {"duration": 1.0, "ramp_in": 0.3, "ramp_out": 0.3, "frequency": 1.0}
    base.update(kw)
    return PlateMotionConfig(**base)


def test_runner_streams_the_motion_law_and_records_truth():
    drv = RecordingDriver()
    sink = Rows()
    runner = PlateRunner(drv, _short_cfg(), log=sink)
    status = runner.run()
    assert status is PlateStatus.FINISHED
    assert len(drv.targets) == runner.n_ticks == 501
    log = np.array(sink.rows)
    assert log.shape == (501, PLATE_ROW_WIDTH)
    col = {n: i for i, (n, _) in enumerate(flat_names(PLATE_LOG_COLUMNS))}
    motion = PlateMotion(_short_cfg(), START)
    k = 137
    np.testing.assert_allclose(drv.targets[k], motion.pose(k * 0.002), atol=1e-12)
    commanded = log[k, [col[f"normal_command_{i}"] for i in range(3)]]
    np.testing.assert_allclose(commanded, motion.normal(k * 0.002), atol=1e-12)
    # the true normal is the measured pose's: this driver is one tick behind the command
    measured = log[k, [col[f"normal_true_{i}"] for i in range(3)]]
    np.testing.assert_allclose(measured, motion.normal((k - 1) * 0.002), atol=1e-12)
    assert log[k, col["t"]] == pytest.approx(k * 0.002)
    assert np.all(np.diff(log[:, col["host_time"]]) >= 0)
    np.testing.assert_allclose(drv.targets[-1], START, atol=1e-12)  # back at the start
    assert drv.calls[-1] == "servo_stop"
    assert runner.step() is PlateStatus.FINISHED  # never resumes


def test_runner_stops_when_servo_is_refused_and_never_resumes():
    drv = RecordingDriver(refuse_at=10)
    sink = Rows()
    runner = PlateRunner(drv, _short_cfg(), log=sink)
    assert runner.run() is PlateStatus.FAULT
    assert "servoL refused" in runner.message
    n_servo = drv.calls.count("servo_l")
    assert drv.calls[-2:] == ["servo_stop", "stop_script"]
    assert runner.step() is PlateStatus.FAULT
    assert drv.calls.count("servo_l") == n_servo
    assert sink.rows[-1][-1] == list(PlateStatus).index(PlateStatus.FAULT)
    assert len(sink.rows) == 11  # 10 good ticks + the fault row


def test_runner_stops_on_safety_stop_without_commanding():
    drv = RecordingDriver(fault_at=5)
    runner = PlateRunner(drv, _short_cfg())
    assert runner.run() is PlateStatus.FAULT
    assert "PROTECTIVE_STOP" in runner.message
    assert len(drv.targets) == 5
    last_servo = max(i for i, c in enumerate(drv.calls) if c == "servo_l")
    assert drv.calls.index("servo_stop") > last_servo


def test_runner_stops_when_the_controller_clock_stalls():
    drv = RecordingDriver()
    runner = PlateRunner(drv, _short_cfg())
    for _ in range(10):
        assert runner.step() is PlateStatus.RUNNING
    frozen = drv.time
    original = drv._servo_l

    def stalled(target):
        ok = original(target)
        drv.time = frozen  # the controller's timestamp no longer advances
        return ok

    drv._servo_l = stalled
    statuses = [runner.step() for _ in range(100)]
    assert statuses[-1] is PlateStatus.FAULT
    assert "timestamp stopped" in runner.message
    assert statuses.index(PlateStatus.FAULT) <= 51  # within 0.1 s at 500 Hz


def test_runner_stops_on_sigint():
    drv = RecordingDriver()
    runner = PlateRunner(drv, _short_cfg(duration=10.0))

    def on_tick(r: PlateRunner) -> None:
        if r.tick == 20:
            os.kill(os.getpid(), signal.SIGINT)

    previous = signal.getsignal(signal.SIGINT)
    assert runner.run(on_tick=on_tick) is PlateStatus.INTERRUPTED
    assert runner.signal_received == signal.SIGINT
    assert len(drv.targets) <= 21
    assert "servo_stop" in drv.calls
    assert signal.getsignal(signal.SIGINT) is previous  # handler restored


def test_pose_matches_a_scipy_reference_for_random_set_ups():
    rng = np.random.default_rng(12)
    for _ in range(20):
        start = np.concatenate([rng.normal(size=3), Rotation.random(random_state=rng).as_rotvec()])
        axis = tuple(rng.normal(size=3))
        normal = tuple(np.cross(axis, rng.normal(size=3)))
        cfg = PlateMotionConfig(axis_tcp=axis, normal_tcp=normal,
                                pivot_tcp=tuple(0.1 * rng.normal(size=3)), amplitude=0.7)
        m = PlateMotion(cfg, start)
        R0 = Rotation.from_rotvec(start[3:])
        a = np.asarray(axis) / np.linalg.norm(axis)
        for t in rng.uniform(0.0, cfg.duration, 5):
            rel = Rotation.from_rotvec(m.angle(t) * a)
            c = np.asarray(cfg.pivot_tcp)
            p_ref = start[:3] + R0.apply(c - rel.apply(c))
            R_ref = R0 * rel
            pose = m.pose(t)
            np.testing.assert_allclose(pose[:3], p_ref, atol=1e-12)
            assert (Rotation.from_rotvec(pose[3:]) * R_ref.inv()).magnitude() < 1e-10
            n_ref = R_ref.apply(np.asarray(normal) / np.linalg.norm(normal))
            np.testing.assert_allclose(m.normal(t), n_ref, atol=1e-12)


# --- the follower's limits on the plate robot -------------------------------------------------


def _limits(**kw):
    from ur_surface.safety import LimitsConfig

    return LimitsConfig(**kw)


def test_limits_refuse_a_start_outside_the_workspace_before_any_command():
    drv = RecordingDriver()
    runner = PlateRunner(drv, _short_cfg(), limits=_limits(workspace_max=(0.5, 1.0, 1.2)))
    assert runner.run() is PlateStatus.FAULT  # START is at x = 0.6
    assert "start pose" in runner.message and "workspace" in runner.message.lower()
    assert drv.targets == [] and "servo_stop" in drv.calls


def test_limits_clamp_the_speed_of_the_commanded_motion():
    drv = RecordingDriver()
    sink = Rows()
    # pivot 0.5 m from the TCP at 1 Hz: the law asks for up to 0.5 * 2 pi * pi/12 = 0.82 m/s
    cfg = _short_cfg(pivot_tcp=(0.0, 0.0, 0.5), amplitude=math.pi / 12)
    runner = PlateRunner(drv, cfg, log=sink, limits=_limits(max_tcp_speed=0.1))
    runner.run()
    steps = np.linalg.norm(np.diff(np.array(drv.targets)[:, :3], axis=0), axis=1)
    assert steps.max() <= 0.1 * 0.002 + 1e-12
    law = PlateMotion(cfg, START)
    law_steps = [np.linalg.norm(law.pose((k + 1) * 0.002)[:3] - law.pose(k * 0.002)[:3])
                 for k in range(len(drv.targets) - 1)]
    assert max(law_steps) > 3 * 0.1 * 0.002  # it was clamped, not slow by itself
    col = {n: i for i, (n, _) in enumerate(flat_names(PLATE_LOG_COLUMNS))}
    sent = np.array(sink.rows)[:, [col[f"command_pose_base_{i}"] for i in range(6)]]
    np.testing.assert_array_equal(sent[: len(drv.targets)], np.array(drv.targets))


def test_limits_stop_when_the_arm_does_not_follow():
    class Stuck(RecordingDriver):
        def _servo_l(self, target_pose_base):
            ok = super()._servo_l(target_pose_base)
            self.pose[:] = START  # accepted, but the arm stays where it was
            return ok

    drv = Stuck()
    cfg = _short_cfg(pivot_tcp=(0.0, 0.0, 0.5), amplitude=0.5, duration=5.0)
    runner = PlateRunner(drv, cfg, limits=_limits(max_pose_deviation=0.01))
    assert runner.run() is PlateStatus.FAULT
    assert "deviation" in runner.message.lower()
    assert drv.calls[-2:] == ["servo_stop", "stop_script"]
    assert runner.step() is PlateStatus.FAULT


def test_a_non_finite_start_pose_is_a_stop_not_a_crash():
    drv = RecordingDriver()
    drv.pose[2] = math.nan
    runner = PlateRunner(drv, _short_cfg())
    assert runner.run() is PlateStatus.FAULT
    assert "bad start pose" in runner.message
    assert drv.targets == [] and "servo_stop" in drv.calls
