"""Limits on the mock: contact force (soft: back off along the normal; hard: stop), TCP speed and
per-tick step (clamp, never jump), workspace box, commanded-vs-actual deviation, tool tilt, the
estimator guard and deadline overruns."""

from __future__ import annotations

import time

import numpy as np
import pytest

from tests.faults.harness import check_safe_stop, fault, latency, run_mock
from ur_surface.controller import ControllerStatus
from ur_surface.estimators import UpdateStatus
from ur_surface.faults import FaultCode, LoopFault
from ur_surface.phases import Phase

PERIOD = 0.002


def _force_norm(run) -> np.ndarray:
    return np.linalg.norm(run.log.vector("wrench_ext_base")[:, :3], axis=1)


# --- contact force ----------------------------------------------------------------------------


def test_hard_force_limit_stops_on_the_first_sample_above_it(tmp_path):
    """The real contact force rises above limits.force_hard: a circle at 157 mm/s on a plane
    tilted by 10 deg climbs faster than the normal damping lets the tool give way (force
    ripple of several newton around f_d = 10 N)."""
    run = run_mock(tmp_path, "sim.surface.carried_by=null",
                   "sim.surface.pose=[0.45, 0.0, 0.2, 0.1745, 0.0, 0.0]",
                   "task.path.circle.frequency=0.5", "task.follow_duration=10",
                   "limits.force_soft=14", "limits.force_hard=15", phase=None)
    d = check_safe_stop(run, FaultCode.FORCE_HARD_LIMIT)
    f = _force_norm(run)
    assert f[d] >= 15.0 and np.all(f[:d] < 15.0)
    assert "exceeded limits.force_hard" in run.result.message


def test_force_reading_above_hard_limit_is_not_hidden_as_a_spike(tmp_path):
    """A jump of 45 N (above limits.spike_force) to |f| = 55 N > force_hard: stop at once."""
    run = run_mock(tmp_path, fault=fault("spike", signal="force", axis=2, magnitude=45.0,
                                         duration=1.0))
    d = check_safe_stop(run, FaultCode.FORCE_HARD_LIMIT)
    assert latency(run) == 1
    assert _force_norm(run)[d] > 50.0


def _backoff_run(tmp_path, *overrides):
    # the force reading rises by 22 N for 0.1 s in settle: 10 N + 22 N > force_soft (30 N)
    return run_mock(tmp_path, "task.settle_duration=1.5", "task.follow_duration=0.05",
                    *overrides, at_tick=100,
                    fault=fault("spike", signal="force", axis=2, magnitude=22.0, duration=0.1))


def test_soft_force_limit_backs_off_along_the_normal(tmp_path):
    run = _backoff_run(tmp_path / "a")
    ticks = run.ticks
    b = np.flatnonzero(ticks["backoff"])
    assert b.size > 20, "the soft limit never engaged"
    assert b[0] == run.injected_tick + 1  # the first sample above force_soft
    assert not ticks["fault"][: b[-1] + 1].any()  # backing off is not a fault
    assert np.all(_force_norm(run)[b] < 50.0)  # never reached force_hard
    c = run.log.vector("command_pose_base")[:, :3]
    n = run.log.vector("normal_est")[b[0]]
    move = c[b[-1]] - c[b[0] - 1]
    assert move @ n > 0.002  # the command moved outward, along the estimated normal ...
    assert np.linalg.norm(move - (move @ n) * n) < 0.1 * (move @ n)  # ... and only along it
    # without the back-off (rate 0) the tool retreats less: the soft limit is what added it
    ref = _backoff_run(tmp_path / "b", "limits.backoff_rate=0")
    assert not ref.ticks["backoff"].any()
    c_ref = ref.log.vector("command_pose_base")[:, :3]
    assert (c_ref[b[-1]] - c_ref[b[0] - 1]) @ n < (move @ n) / 1.1
    # the run went on afterwards (back-off is not a stop)
    assert run.result.fault in (0, LoopFault.CONTACT_LOST), run.result.message


# --- command clamps ---------------------------------------------------------------------------


@pytest.mark.parametrize("override", ["limits.max_tcp_speed=0.002",
                                      "limits.max_step_translation=0.000004"])
def test_command_step_is_clamped_never_jumps(tmp_path, override):
    """The approach asks for 10 um/tick (5 mm/s); the limit allows 4 um/tick (2 mm/s)."""
    run = run_mock(tmp_path, override, "task.approach_max_distance=0.004", phase=None)
    steps = np.linalg.norm(np.diff([e.data[:3] for e in run.driver.commands()], axis=0), axis=1)
    assert steps.size > 100
    assert steps.max() <= 4e-6 * (1 + 1e-9)
    assert np.median(steps) > 3.9e-6  # clamped, not stalled
    # the approach target ran ahead of the clamped command: no contact within the distance
    check_safe_stop(run, LoopFault.NO_CONTACT)


def test_workspace_box(tmp_path):
    """The box floor is 5 mm below the start: the approach command may not cross it."""
    run = run_mock(tmp_path, "limits.workspace_min=[-1.0, -1.0, 0.21]", phase=None)
    d = check_safe_stop(run, FaultCode.WORKSPACE)
    assert run.phase_of_row(d) is Phase.APPROACH
    z = np.array([e.data[2] for e in run.driver.commands()])
    assert z.min() >= 0.21  # nothing outside the box was sent
    assert z[-1] - 1.5e-5 < 0.21  # the next step would have crossed it
    assert "workspace box" in run.result.message


def test_pose_deviation(tmp_path):
    """servoL lags ~0.5 mm behind a 5 mm/s approach; allow 0.3 mm."""
    run = run_mock(tmp_path, "limits.max_pose_deviation=0.0003", phase=None)
    d = check_safe_stop(run, FaultCode.DEVIATION)
    assert run.phase_of_row(d) is Phase.APPROACH
    approach = run.log.ticks["phase"][:d] == Phase.APPROACH  # the rest before it sends nothing
    sent = run.log.vector("command_pose_base")[:d, :3][approach]
    actual = run.log.vector("tcp_pose_base")[:d, :3][approach]
    assert len(sent) > 10 and np.all(np.linalg.norm(sent - actual, axis=1) <= 0.0003)
    assert "deviates from the commanded" in run.result.message


def test_tilt_limit(tmp_path):
    """The measured tool z-axis turns 0.05 rad away from its start direction (below the spike
    threshold, so it is taken as real); limits.max_tilt = 0.03 rad."""
    run = run_mock(tmp_path, "limits.max_tilt=0.03",
                   fault=fault("spike", signal="pose", axis=3, magnitude=0.05, duration=1.0))
    check_safe_stop(run, FaultCode.TILT)
    assert latency(run) == 1
    assert "tilted" in run.result.message


# --- estimator guard --------------------------------------------------------------------------


def test_no_estimator_update_without_excitation(tmp_path):
    """In settle the path stands still; with limits.min_excitation_speed above the path speed
    (16 mm/s) the follow phase slides too slowly too: the estimate is kept, the status says so."""
    run = run_mock(tmp_path, "limits.min_excitation_speed=0.05", "task.follow_duration=0.5",
                   phase=None)
    ticks, n = run.ticks, run.log.vector("normal_est")
    servo = ticks["phase"] >= Phase.SETTLE
    assert servo.sum() > 300
    assert np.all(ticks["controller_status"][servo] == ControllerStatus.ESTIMATE_HELD)
    assert np.all(ticks["estimator_status"][servo] == UpdateStatus.INITIAL)  # never updated
    np.testing.assert_array_equal(n[servo], np.broadcast_to(n[servo][0], n[servo].shape))
    assert np.all(np.isfinite(n[servo]))
    # the contact point did slide, slower than the threshold
    v = np.linalg.norm(run.log.vector("contact_velocity_base"), axis=1)
    follow = ticks["phase"] == Phase.FOLLOW
    assert 0.001 < np.median(v[follow]) < 0.05


def test_estimator_updates_when_excited(tmp_path):
    """The control case of the test above: with the default threshold the follow phase does
    update the estimate (so the guard, not something else, held it)."""
    run = run_mock(tmp_path, "task.follow_duration=0.5", phase=None)
    ticks = run.ticks
    follow = ticks["phase"] == Phase.FOLLOW
    assert np.any(ticks["controller_status"][follow] == ControllerStatus.OK)
    settle = ticks["phase"] == Phase.SETTLE
    assert np.mean(ticks["controller_status"][settle] == ControllerStatus.ESTIMATE_HELD) > 0.9


# --- deadline overruns ------------------------------------------------------------------------


#: a miss is a period above 2 x nominal (4 ms) here, so that scheduler noise on a loaded
#: machine does not add misses; the slow ticks take 7 ms
TOLERANCE = "robot.deadline_tolerance=1.0"


def _slow_ticks(start: int, every: int = 1, count: int = 10**9, sleep: float = 0.007):
    n = {"i": 0}

    def hook(loop) -> None:
        if loop.phase is Phase.SETTLE:
            i = n["i"]
            n["i"] += 1
            if start <= i < start + count and (i - start) % every == 0:
                time.sleep(sleep)
    return hook


def test_deadline_overruns_in_a_row_are_a_fault(tmp_path):
    """Every settle tick from the 50th takes 7 ms (> 2 x 2 ms); 10 in a row is a fault.
    (The mock is unpaced; the recording driver tells the loop it is paced so misses count.)"""
    run = run_mock(tmp_path, TOLERANCE, phase=Phase.SETTLE, at_tick=49, fault=None, paced=True,
                   extra=_slow_ticks(50))
    d = check_safe_stop(run, FaultCode.DEADLINE_OVERRUNS)
    miss = run.ticks["deadline_miss"]
    assert np.all(miss[d - 9 : d + 1])
    assert not miss[d - 10]  # exactly limits.max_consecutive_overruns in a row
    assert "deadlines in a row" in run.result.message


def test_scattered_overruns_are_counted_not_a_fault(tmp_path):
    run = run_mock(tmp_path, TOLERANCE, "task.follow_duration=0.05", phase=None, paced=True,
                   extra=_slow_ticks(50, every=3, count=60))
    assert run.result.fault != FaultCode.DEADLINE_OVERRUNS, run.result.message
    assert run.log.meta["deadline_misses"] >= 20
    assert run.result.deadline_misses == run.log.meta["deadline_misses"]
