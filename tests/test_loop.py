"""The servo loop on the mock driver: the whole start-approach-settle-follow-retract sequence.

Issue 3's must-show: with each estimator, contact is kept (the force along the true normal stays
in a band around f_d after the approach) and the estimate converges towards the true normal of
the mock's surface. The surface is a static plane tilted 10 deg about the base x-axis, so the
initial estimate (-z of the start tool, pointing straight up) is 10 deg off; the circle runs at
0.5 Hz (157 mm/s) so that the gradient estimators, whose rate scales with |v|^2, converge within
the test's 20 s of following.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from ur_surface.config import load_config
from ur_surface.log import load_log
from ur_surface.loop import run_session
from ur_surface.phases import Phase
from ur_surface_sim.mock_driver import MockDriver
from ur_surface_sim.world import World

CONFIG = Path(__file__).resolve().parents[1] / "config" / "paper.yaml"
TILT = math.radians(10.0)
TILTED_PLANE = [
    "sim.surface.carried_by=null",
    f"sim.surface.pose=[0.45, 0.0, 0.2, {TILT!r}, 0.0, 0.0]",
    "task.path.circle.frequency=0.5",
]


def _angles_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between the rows of (N, 3) unit vectors [deg]."""
    c = np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0)
    return np.degrees(np.arccos(c))


def _run(tmp_path: Path, estimator: str, follow: float, extra: list[str] | None = None):
    config = load_config(
        CONFIG,
        [*TILTED_PLANE, f"task.follow_duration={follow}", *(extra or [])],
        estimator=estimator,
    )
    driver = MockDriver(World(config.sim), "follower", config.robot.servo_settings())
    with driver:
        result = run_session(config, driver, log_dir=tmp_path, log_name=estimator,
                             handle_signals=False)
    return config, result, load_log(result.log_path)


@pytest.fixture(scope="module", params=["ial", "rgd", "rgd-re", "rgd-n"])
def session(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(f"loop_{request.param}")
    return request.param, *_run(tmp, request.param, follow=20.0)


def test_sequence_completes_through_every_phase(session) -> None:
    _, _, result, log = session
    assert result.exit_code == 0, result.message
    assert result.fault == 0
    assert log.complete
    phases = log.ticks["phase"]
    seen = [int(p) for i, p in enumerate(phases) if i == 0 or p != phases[i - 1]]
    assert seen == [Phase.ZERO_FT, Phase.APPROACH, Phase.SETTLE, Phase.FOLLOW, Phase.RETRACT]
    assert result.ticks == len(log.ticks)
    # nothing is sent that the log does not show, and every sent command is finite; the rest
    # before the zeroing sends nothing
    commanded = phases >= Phase.APPROACH
    assert np.isfinite(log.vector("command_pose_base")[commanded]).all()
    assert np.isnan(log.vector("command_pose_base")[~commanded]).all()


def test_follow_lasts_the_configured_robot_time(session) -> None:
    _, config, _, log = session
    follow = log.ticks["phase"] == Phase.FOLLOW
    t = log.ticks["t"][follow]
    assert t[-1] - t[0] == pytest.approx(config.task.follow_duration, abs=2 * 0.002)
    # the measured period is used as dt, and it is the nominal one on the mock
    assert np.allclose(log.ticks["dt"][follow], 0.002)


def test_contact_is_kept_in_a_band_around_the_desired_force(session) -> None:
    _, config, _, log = session
    follow = log.ticks["phase"] == Phase.FOLLOW
    n_true = log.vector("normal_true")[follow]
    f_ext = log.vector("wrench_ext_base")[follow, :3]
    f_normal = np.einsum("ij,ij->i", f_ext, n_true)  # the surface pushes back along +n
    f_d = config.controller.desired_force
    assert abs(np.mean(f_normal) - f_d) < 0.5
    # the circle crosses the tilted plane's height at 27 mm/s; the normal damping (225 N s/m)
    # makes that a few newton of force ripple, never a loss of contact or a jump to the limit
    assert np.min(f_normal) > 0.2 * f_d
    assert np.max(f_normal) < 2.0 * f_d
    assert np.percentile(np.abs(f_normal - f_d), 90) < 0.8 * f_d


def test_estimate_converges_towards_the_true_normal(session) -> None:
    name, _, _, log = session
    follow = log.ticks["phase"] == Phase.FOLLOW
    err = _angles_deg(log.vector("normal_est")[follow], log.vector("normal_true")[follow])
    assert err[0] == pytest.approx(10.0, abs=0.5)  # starts at -z of the start tool
    last_second = err[-500:]
    if name == "ial":
        # Table I's IAL gains (gamma 1, beta 0.8) are slow: it must move, monotonically on
        # average, towards the truth
        assert last_second.mean() < err[0] - 1.5
    else:
        # the gradient estimators reach a floor of about 1.6 deg: the contact-depth ripple
        # (force ripple / 5 kN/m) gives the measured velocity a normal component
        assert last_second.mean() < 3.0
    quarters = [q.mean() for q in np.array_split(err, 4)]
    assert all(b < a + 0.1 for a, b in itertools.pairwise(quarters)), quarters


def test_estimate_keeps_unit_norm_and_the_initial_hemisphere(session) -> None:
    _, _, _, log = session
    servo = np.isin(log.ticks["phase"], [Phase.SETTLE, Phase.FOLLOW, Phase.RETRACT])
    n = log.vector("normal_est")[servo]
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-9)
    assert (n[:, 2] > 0.0).all()


def test_tool_z_is_aligned_to_minus_the_estimate(session) -> None:
    """Algorithm 1: the desired orientation's z-axis is -n_hat on every controlled tick."""
    from scipy.spatial.transform import Rotation

    _, _, _, log = session
    follow = log.ticks["phase"] == Phase.FOLLOW
    R_d = Rotation.from_rotvec(log.vector("desired_pose_base")[follow, 3:])
    z_d = R_d.as_matrix()[:, :, 2]
    n = log.vector("normal_est")[follow]
    assert np.allclose(z_d, -n, atol=1e-6)


def test_timing_is_recorded_every_tick(session) -> None:
    _, _, _, log = session
    controlled = np.isin(log.ticks["phase"], [Phase.SETTLE, Phase.FOLLOW])
    assert np.isfinite(log.ticks["compute_us"][controlled]).all()
    assert (log.ticks["compute_us"][controlled] > 0).all()
    # NaN only where nothing was sent: the approach tick that detected contact
    servo = log.ticks["phase"] >= Phase.APPROACH
    assert np.count_nonzero(np.isnan(log.ticks["compute_us"][servo])) <= 1
    assert np.isfinite(log.ticks["period_us"][servo][1:]).all()
    # an unpaced mock never counts a deadline miss (its periods are not real time)
    assert not log.ticks["deadline_miss"].any()


def test_path_from_csv_is_followed(tmp_path: Path) -> None:
    """A CSV path (relative to the contact pose, start tool frame): a 40 mm straight line."""
    t = np.linspace(0.0, 4.0, 41)
    x = 0.01 * t  # 10 mm/s along the start tool's x
    rows = np.column_stack([t, x, np.zeros_like(t), np.zeros_like(t), np.zeros((t.size, 3))])
    csv = tmp_path / "line.csv"
    np.savetxt(csv, rows, delimiter=",", header="t,x,y,z,rx,ry,rz", comments="")
    _, result, log = _run(
        tmp_path,
        "rgd",
        follow=4.0,
        extra=["task.path.kind=csv", f"task.path.csv.file={csv}", "task.path.csv.frame=start_tool"],
    )
    assert result.exit_code == 0, result.message
    follow = log.ticks["phase"] == Phase.FOLLOW
    p_d = log.vector("desired_pose_base")[follow, :3]
    travelled = np.linalg.norm(p_d[-1] - p_d[0])
    assert travelled == pytest.approx(0.04, abs=0.002)
    p = log.vector("tcp_pose_base")[follow, :3]
    assert np.linalg.norm(p[-1] - p[0]) == pytest.approx(0.04, abs=0.01)


def test_estimate_is_held_while_the_force_builds_up(session) -> None:
    """SETTLE: the tool still moves along the normal, so the estimator is not updated."""
    _, _, _, log = session
    settle = log.ticks["phase"] == Phase.SETTLE
    n = log.vector("normal_est")[settle]
    assert settle.any()
    assert np.array_equal(n, np.broadcast_to(n[0], n.shape))


class _StopShowsLate:
    """A driver stand-in whose state shows a protective stop only from its third read."""

    class servo:  # noqa: N801 (the Driver attribute's name)
        period = 0.002

    def __init__(self, reads_before_stop: int | None) -> None:
        self.reads = 0
        self.reads_before_stop = reads_before_stop

    def read_state(self, out):
        from ur_surface.drivers.base import SafetyBit

        self.reads += 1
        stopped = (self.reads_before_stop is not None
                   and self.reads > self.reads_before_stop)
        out.safety_status_bits = int(SafetyBit.PROTECTIVE_STOP if stopped else SafetyBit.NORMAL)
        return out


def test_a_rejected_servol_is_named_by_the_stop_that_shows_right_after():
    from types import SimpleNamespace

    from ur_surface.faults import FaultCode
    from ur_surface.loop.session import _rejection_cause

    loop = SimpleNamespace(fault=int(FaultCode.SERVO_REJECTED))
    late = _StopShowsLate(reads_before_stop=2)
    assert _rejection_cause(loop, late, FaultCode.SERVO_REJECTED) == FaultCode.PROTECTIVE_STOP
    assert loop.fault == FaultCode.PROTECTIVE_STOP and late.reads == 3
    never = _StopShowsLate(reads_before_stop=None)  # the state never shows a cause
    assert _rejection_cause(loop, never, FaultCode.SERVO_REJECTED) == FaultCode.SERVO_REJECTED
    other = _StopShowsLate(reads_before_stop=0)  # other faults are not re-read
    assert _rejection_cause(loop, other, FaultCode.TILT) == FaultCode.TILT and other.reads == 0
