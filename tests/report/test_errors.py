"""ur_surface.report.errors on small synthetic logs with known errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.report.synthetic import DT, FOLLOW, _columns, _synthetic
from ur_surface import report
from ur_surface.report import LoadedLog


def test_known_in_plane_offset_and_tilt_give_exactly_those_numbers():
    run = report.run_errors(_synthetic())
    row = run.row()
    assert row.n_ticks == 2000
    assert row.position_mean_mm == pytest.approx(2.0, abs=1e-9)
    assert row.position_std_mm == pytest.approx(0.0, abs=1e-9)
    assert row.angle_mean_deg == pytest.approx(3.0, abs=1e-6)
    assert row.angle_std_deg == pytest.approx(0.0, abs=1e-6)
    assert run.t[0] == 0.0
    assert run.t[-1] == pytest.approx(1999 * DT)


def test_mean_and_std_of_a_varying_error():
    row = report.run_errors(_synthetic(in_plane_mm=(1.0, 3.0))).row()
    assert row.position_mean_mm == pytest.approx(2.0, abs=1e-9)
    assert row.position_std_mm == pytest.approx(1.0, abs=1e-9)  # population std


def test_plane_from_the_desired_path_when_not_logged():
    row = report.run_errors(_synthetic(with_plane_normal=False)).row()
    assert row.position_mean_mm == pytest.approx(2.0, abs=1e-6)


def test_out_of_plane_offset_is_ignored():
    a = report.run_errors(_synthetic(out_of_plane_mm=0.0)).row()
    b = report.run_errors(_synthetic(out_of_plane_mm=25.0)).row()
    assert a.position_mean_mm == pytest.approx(b.position_mean_mm, abs=1e-9)


IDENTITY = [0.0] * 6
#: a plate robot facing the follower: its base 1.15 m along the follower's x, yawed by pi
FACING = [1.15, 0.0, 0.0, 0.0, 0.0, math.pi]


def _plate_log(host_start: float, duration: float, rate: float = 500.0,
               base_pose_follower=IDENTITY) -> LoadedLog:
    """Plate log whose normal, in the *follower's* base frame, tilts about y by
    pi/12 sin(0.5 host_time); stored in the plate robot's base frame."""
    ht = host_start + np.arange(0.0, duration, 1.0 / rate)
    ang = (math.pi / 12) * np.sin(0.5 * ht)
    normal_follower = np.column_stack([np.sin(ang), np.zeros_like(ang), np.cos(ang)])
    meta = {}
    if base_pose_follower is not None:
        meta["base_pose_follower"] = list(base_pose_follower)
        R = Rotation.from_rotvec(base_pose_follower[3:])
        normal_plate = R.inv().apply(normal_follower)
    else:
        normal_plate = normal_follower
    ticks = _columns({"t": ht - host_start, "host_time": ht, "normal_true": normal_plate})
    return LoadedLog(ticks=ticks, label="plate", follow_phase=None, meta=meta)


def test_alignment_interpolates_the_plate_normal_at_follower_host_times():
    plate = _plate_log(1000.0, 10.0)
    host = 1002.0 + np.arange(0.0, 5.0, 0.0021)  # other rate, other phase
    n = report.align_true_normal(host, plate.ticks["host_time"],
                                 np.column_stack([plate.ticks[f"normal_true_{i}"]
                                                  for i in range(3)]))
    ang = (math.pi / 12) * np.sin(0.5 * host)
    expected = np.column_stack([np.sin(ang), np.zeros_like(ang), np.cos(ang)])
    np.testing.assert_allclose(n, expected, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    outside = report.align_true_normal(np.array([999.0, 1011.0]), plate.ticks["host_time"],
                                       np.ones((plate.ticks.shape[0], 3)))
    assert np.all(np.isnan(outside))


def _two_robot_follower() -> LoadedLog:
    """Follower log whose estimate is 3 deg off the plate's normal at each host time."""
    ticks = _synthetic(n_follow=1000, n_other=50).ticks.copy()
    ht = ticks["host_time"]
    ang = (math.pi / 12) * np.sin(0.5 * ht)
    n_true = np.column_stack([np.sin(ang), np.zeros_like(ang), np.cos(ang)])
    # tilted 3 deg further about y: the estimate is n(ang + 3 deg)
    n_est = Rotation.from_rotvec(np.radians(3.0) * np.tile([0.0, 1.0, 0.0], (len(ht), 1))).apply(
        n_true
    )
    for i in range(3):
        ticks[f"normal_est_{i}"] = n_est[:, i]
        ticks[f"normal_true_{i}"] = np.nan  # a real robot knows no truth
    return LoadedLog(ticks=ticks, label="ial", follow_phase=FOLLOW, meta={})


def test_plate_normals_are_rotated_into_the_followers_base_frame():
    follower = _two_robot_follower()
    host = follower.ticks["host_time"]
    plate = _plate_log(host[0] - 1.0, host[-1] - host[0] + 2.0, base_pose_follower=FACING)
    run = report.run_errors(follower, plate)  # the rotation from the plate log's meta
    assert run.angular_error_deg == pytest.approx(np.full(run.t.size, 3.0), abs=1e-4)
    # wrongly taken as coincident frames, the tilt is mirrored, n(-ang): |2 ang + 3| deg
    wrong = report.run_errors(follower, plate, plate_base_pose_follower=IDENTITY)
    ht = follower.ticks["host_time"][follower.ticks["phase"] == FOLLOW]
    ang_deg = np.degrees((math.pi / 12) * np.sin(0.5 * ht))
    assert wrong.angular_error_deg == pytest.approx(np.abs(2 * ang_deg + 3.0), abs=1e-4)
    # the option overrides the meta; without either the report refuses
    same = report.run_errors(follower, plate, plate_base_pose_follower=FACING)
    np.testing.assert_allclose(same.angular_error_deg, run.angular_error_deg)
    unknown = _plate_log(host[0] - 1.0, 100.0, base_pose_follower=None)
    with pytest.raises(ValueError, match="base_pose_follower"):
        report.run_errors(follower, unknown)


def test_two_log_report_uses_the_plate_log_and_drops_ticks_outside_it():
    # follower log whose estimate is tilted 3 deg from the plate's normal at each host time
    follower = _synthetic(n_follow=1000, n_other=50)
    ticks = follower.ticks.copy()
    ht = ticks["host_time"]
    ang = (math.pi / 12) * np.sin(0.5 * ht)
    n_true = np.column_stack([np.sin(ang), np.zeros_like(ang), np.cos(ang)])
    n_est = Rotation.from_rotvec(np.radians(3.0) * np.tile([0.0, 1.0, 0.0], (len(ht), 1))).apply(
        n_true
    )
    for i in range(3):
        ticks[f"normal_est_{i}"] = n_est[:, i]
        ticks[f"normal_true_{i}"] = np.nan  # a real robot knows no truth
    follower = LoadedLog(ticks=ticks, label="ial", follow_phase=FOLLOW, meta={})
    # the plate log starts 0.5 s before following and lasts 2 s: it covers 1.5 s of the 2 s
    follow_host = ht[ticks["phase"] == FOLLOW]
    plate = _plate_log(follow_host[0] - 0.5, 2.0)
    run = report.run_errors(follower, plate)
    assert run.angular_error_deg == pytest.approx(np.full(run.t.size, 3.0), abs=1e-4)
    expected = np.sum((follow_host >= plate.ticks["host_time"][0])
                      & (follow_host <= plate.ticks["host_time"][-1]))
    assert run.t.size == expected < 1000


# --- without a true normal (a real part, the fake controller): issue 13 --------------------


def test_a_log_without_truth_reports_everything_but_the_angle():
    # before: ValueError "no follow-phase tick with a known true normal"
    run = report.run_errors(_synthetic(with_truth=False))
    row = run.row()
    assert run.angular_error_deg is None and run.truth is None
    assert row.angle_mean_deg is None and row.angle_std_deg is None
    assert row.position_mean_mm == pytest.approx(2.0, abs=1e-9)
    assert row.n_ticks == 2000


def test_a_log_without_true_normal_columns_reports_too():
    log = _synthetic()
    names = [n for n in log.ticks.dtype.names if not n.startswith("normal_true")]
    ticks = log.ticks[names]
    run = report.run_errors(LoadedLog(ticks=ticks, label="rgd", follow_phase=FOLLOW, meta={}))
    assert run.angular_error_deg is None and run.row().position_mean_mm == pytest.approx(2.0)


def test_force_along_the_estimate_tilt_held_and_refused():
    run = report.run_errors(_synthetic(with_truth=False, force_n=(9.0, 11.0), held_every=4,
                                       refused_every=10, tool_tilt_deg=7.0,
                                       config={"controller": {"desired_force": 10.0}}))
    row = run.row()
    # the in-plane 3 N (friction) is not along the estimate; 9 and 11 N alternate
    assert row.force_mean_n == pytest.approx(10.0, abs=1e-9)
    assert row.force_std_n == pytest.approx(1.0, abs=1e-9)
    assert row.desired_force_n == 10.0
    assert row.tilt_end_deg == pytest.approx(7.0, abs=1e-9)
    assert row.tilt_max_deg == pytest.approx(7.0, abs=1e-9)
    follow = np.arange(300, 2300)  # the follow ticks of the synthetic log
    assert row.held_ticks == np.sum(follow % 4 == 0)
    assert row.refused_ticks == np.sum((follow % 10 == 1) & (follow % 4 != 0))
    n_end = run.normal_est_base[-1]
    assert row.normal_end_base == pytest.approx(tuple(n_end / np.linalg.norm(n_end)))
    c = np.clip(n_end @ run.initial_normal_base / np.linalg.norm(n_end), -1.0, 1.0)
    assert row.estimate_moved_deg == pytest.approx(np.degrees(np.arccos(c)))


def test_turn_rate_of_a_steadily_turning_estimate():
    t = np.arange(1000) * DT
    a = np.radians(2.0) * t  # 2 deg/s about y
    n = np.column_stack([np.sin(a), np.zeros_like(a), np.cos(a)])
    rate = report.errors.turn_rate(t, n)
    s = round(report.errors.TURN_RATE_SPAN / DT)
    assert np.all(np.isnan(rate[:s]))
    np.testing.assert_allclose(rate[s:], 2.0, rtol=1e-6)


def test_along_path_lag_of_a_follower_that_trails_by_a_fixed_time():
    t = np.arange(2000) * DT
    w = 2 * math.pi * 0.05
    circle = lambda tt: np.column_stack([0.05 * np.cos(w * tt), 0.05 * np.sin(w * tt),  # noqa: E731
                                         np.zeros_like(tt)])
    lag = report.errors.along_path_lag(circle(t - 0.1), circle(t), np.array([0.0, 0.0, 1.0]), t)
    # 0.1 s behind at 15.7 mm/s: 1.57 mm (chord, to 1e-4)
    np.testing.assert_allclose(lag[1:-1] * 1e3, 0.05 * w * 0.1 * 1e3, rtol=1e-3)


def test_a_repeated_controller_timestamp_gives_no_division_warning():
    log = _synthetic()
    ticks = log.ticks.copy()
    ticks["t"][500] = ticks["t"][499]  # the fake repeats a timestamp when it falls behind
    with np.errstate(all="raise"):
        run = report.run_errors(LoadedLog(ticks=ticks, label="rgd", follow_phase=FOLLOW,
                                          meta={}))
    assert np.isfinite(run.path_speed)


def test_a_plate_log_as_the_followers_is_refused_with_what_to_do(tmp_path):
    from ur_surface.log import LogWriter
    from ur_surface.plate import PLATE_LOG_COLUMNS

    w = LogWriter(tmp_path / "p", PLATE_LOG_COLUMNS, meta={"role": "plate"}).start()
    w.row[:] = 0.0
    assert w.commit()
    path = w.close({})
    with pytest.raises(report.PlateLogError, match=r"plate robot's log.*--plate"):
        report.load_follower(path)


def test_logs_whose_times_do_not_overlap_give_both_spans():
    follower = _two_robot_follower()
    host = follower.ticks["host_time"]
    plate = _plate_log(host[-1] + 100.0, 10.0, base_pose_follower=FACING)
    with pytest.raises(ValueError, match="do not overlap") as err:
        report.run_errors(follower, plate)
    msg = str(err.value)
    assert msg.count("UTC") >= 2 and "(2.0 s)" in msg and "(10.0 s)" in msg


def test_a_log_that_never_followed_says_so_with_the_runs_message():
    log = _synthetic(n_follow=0, n_other=100)
    log = LoadedLog(ticks=log.ticks, label="rgd", follow_phase=FOLLOW,
                    meta={"message": "stopped in phase APPROACH: NO_CONTACT"})
    with pytest.raises(ValueError, match=r"never reached the follow phase \(stopped in phase "
                                         r"APPROACH: NO_CONTACT\)"):
        report.run_errors(log)



def _faulted() -> LoadedLog:
    """A synthetic log of a run that stopped on TILT (43) while following."""
    log = _synthetic()
    log.meta.update(fault=43, message="stopped in phase FOLLOW: TILT: the tool z-axis tilted")
    return log


def test_a_run_that_stopped_on_a_fault_says_so_in_the_contact_table():
    """A faulted run's rows cover only the ticks before the fault: the report says which."""
    clean = report.run_errors(_synthetic()).row()
    assert clean.ended is None
    log = _faulted()
    row = report.run_errors(log).row()
    assert row.ended == log.meta["message"]
    assert row.follow_s == pytest.approx((2000 - 1) * DT)
    text = report.format_contact_table([clean, row])
    faulted = [line for line in text.splitlines() if "TILT" in line]
    assert len(faulted) == 1
    assert f"after {row.follow_s:.2f} s of following" in faulted[0]


def test_a_faulted_run_is_named_with_its_fault_in_the_legends():
    from ur_surface.report import plotting

    run = report.run_errors(_faulted())
    assert plotting.name(run, [run]).endswith(f", TILT after {run.t[-1]:.1f} s")
    clean = report.run_errors(_synthetic())
    assert "after" not in plotting.name(clean, [clean])
