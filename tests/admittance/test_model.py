"""ur_surface.admittance.model: refusals and shapes (a refused step changes nothing), reset,
read-only state, and ``step_aligned`` (Algorithm-2 gains) against ``step``."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.admittance._support import (
    DT,
    GOOD,
    I3,
    Z3,
    aligned_matrices,
    assert_state_equal,
    random_axis_gains,
    state,
    warmed_up,
    with_value,
)
from ur_surface.admittance import Admittance, AdmittanceStatus


@pytest.mark.parametrize(
    ("args", "dt", "status"),
    [
        (with_value(0, 0, None, math.nan), DT, AdmittanceStatus.NON_FINITE),
        (with_value(0, 4, None, math.inf), DT, AdmittanceStatus.NON_FINITE),
        (with_value(0, 2, None, -math.inf), DT, AdmittanceStatus.NON_FINITE),
        (with_value(1, 0, 1, math.nan), DT, AdmittanceStatus.NON_FINITE),
        (with_value(2, 2, 2, math.inf), DT, AdmittanceStatus.NON_FINITE),
        (with_value(3, 1, 0, math.nan), DT, AdmittanceStatus.NON_FINITE),
        (with_value(4, 0, 0, math.nan), DT, AdmittanceStatus.NON_FINITE),
        (with_value(5, 1, 2, -math.inf), DT, AdmittanceStatus.NON_FINITE),
        (with_value(6, 2, 1, math.nan), DT, AdmittanceStatus.NON_FINITE),
        ([GOOD[0], Z3, Z3, Z3, *GOOD[4:]], DT, AdmittanceStatus.SINGULAR),
        ([*GOOD[:4], Z3, Z3, Z3], DT, AdmittanceStatus.SINGULAR),
        (list(GOOD), 0.0, AdmittanceStatus.BAD_DT),
        (list(GOOD), -DT, AdmittanceStatus.BAD_DT),
        (list(GOOD), math.nan, AdmittanceStatus.BAD_DT),
        (list(GOOD), math.inf, AdmittanceStatus.BAD_DT),
        (list(GOOD), 1.5, AdmittanceStatus.BAD_DT),
        (list(GOOD), None, AdmittanceStatus.BAD_DT),
        (list(GOOD), "0.002", AdmittanceStatus.BAD_DT),
    ],
)
def test_refused_step_leaves_the_state_unchanged(args, dt, status):
    adm, twin = warmed_up(), warmed_up()
    before = state(adm)
    assert adm.step(*args, dt) is status
    assert adm.status is status and adm.status.refused
    assert_state_equal(state(adm), before)
    # a valid step afterwards continues exactly as if the refused one never happened
    adm.step(*GOOD, DT)
    twin.step(*GOOD, DT)
    assert adm.status is AdmittanceStatus.OK and not adm.status.refused
    assert_state_equal(state(adm), state(twin))


@pytest.mark.parametrize(
    ("index", "bad"),
    [
        (0, np.zeros(5)),
        (0, np.zeros(7)),
        (0, np.zeros((6, 1))),
        (0, [0.0] * 6),
        (1, np.eye(2)),
        (1, np.eye(4)),
        (1, np.zeros((4, 3))),
        (2, np.zeros((4, 3))),
        (3, np.zeros((3, 4))),
        (3, np.zeros((4, 3))),
        (4, np.zeros((4, 3))),
        (5, np.zeros((4, 3))),
        (6, np.zeros((4, 3))),
        (6, np.zeros(3)),
        (2, [[1.0, 0.0, 0.0]] * 3),
        (5, 1.0),
    ],
)
def test_wrong_shapes_raise_value_error_and_change_nothing(index, bad):
    adm = warmed_up()
    before = state(adm)
    args = list(GOOD)
    args[index] = bad
    with pytest.raises(ValueError, match=r"must be a \(6,\) ndarray and the gain matrices"):
        adm.step(*args, DT)
    assert_state_equal(state(adm), before)


def test_fresh_and_reset_state_is_at_rest_with_status_initial():
    adm = warmed_up()
    assert adm.status is AdmittanceStatus.OK
    adm.reset()
    assert adm.status is AdmittanceStatus.INITIAL
    for arr, expected in zip(state(adm), [np.zeros(3), np.zeros(3), [0, 0, 0, 1.0],
                                          np.zeros(3), I3], strict=True):
        np.testing.assert_array_equal(arr, expected)


def test_state_views_are_read_only():
    adm = Admittance()
    for arr in (adm.x_e, adm.xd_e, adm.q_e, adm.omega_e, adm.R_e):
        assert not arr.flags.writeable


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"x_e": [0.0, math.nan, 0.0]}, "x_e must be a finite"),
        ({"xd_e": [0.0, 0.0]}, "xd_e must be a finite"),
        ({"omega_e": np.zeros((3, 1))}, "omega_e must be a finite"),
        ({"R_e": 2.0 * I3}, "R_e must be a rotation matrix"),
        ({"R_e": np.diag([1.0, 1.0, -1.0])}, "R_e must be a rotation matrix"),
        ({"R_e": np.eye(2)}, "R_e must be a rotation matrix"),
    ],
)
def test_reset_rejects_bad_state(kwargs, match):
    adm = warmed_up()
    before = state(adm)
    with pytest.raises(ValueError, match=match):
        adm.reset(**kwargs)
    assert_state_equal(state(adm), before)


def test_bumpless_reset_makes_the_compliant_pose_the_measured_one():
    rng = np.random.default_rng(25)
    p_act, R_act = rng.normal(size=3), Rotation.random(random_state=rng).as_matrix()
    p_d, R_d = rng.normal(size=3), Rotation.random(random_state=rng).as_matrix()
    adm = Admittance()
    adm.reset(x_e=p_act - p_d, R_e=R_act @ R_d.T)
    p_out, R_out = np.empty(3), np.empty((3, 3))
    p_c, R_c = adm.compliant_pose(p_d, R_d, p_out, R_out)
    assert p_c is p_out and R_c is R_out
    np.testing.assert_allclose(p_c, p_act, atol=1e-15)
    np.testing.assert_allclose(R_c, R_act, atol=1e-14)


def test_step_aligned_equals_step_with_the_aligned_matrices():
    rng = np.random.default_rng(26)
    full, fast = Admittance(), Admittance()
    R0 = Rotation.from_rotvec([0.4, -0.3, 0.6]).as_matrix()
    full.reset(x_e=[0.01, 0.0, -0.02], R_e=R0)
    fast.reset(x_e=[0.01, 0.0, -0.02], R_e=R0)
    for _ in range(300):
        n = rng.normal(size=3) * rng.uniform(0.5, 2.0)  # not unit: normalised by both
        gp, go = random_axis_gains(rng), random_axis_gains(rng)
        w = np.concatenate([rng.normal(size=3) * 10.0, rng.normal(size=3)])
        h = rng.uniform(0.001, 0.008)
        assert full.step(w, *aligned_matrices(n, gp), *aligned_matrices(n, go), h) is (
            AdmittanceStatus.OK)
        assert fast.step_aligned(w, n, gp, go, h) is AdmittanceStatus.OK
        for a, b in zip(state(fast), state(full), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize(
    ("w", "n", "gp", "dt", "status"),
    [
        (np.array([math.nan, 0, 0, 0, 0, 0.0]), None, None, DT, AdmittanceStatus.NON_FINITE),
        (None, np.array([0.0, math.nan, 1.0]), None, DT, AdmittanceStatus.NON_FINITE),
        (None, None, (2.5, 2.5, 500.0, math.inf, 270.0, 0.0), DT, AdmittanceStatus.NON_FINITE),
        (None, None, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), DT, AdmittanceStatus.SINGULAR),
        (None, None, None, 0.0, AdmittanceStatus.BAD_DT),
        (None, None, None, math.nan, AdmittanceStatus.BAD_DT),
        (None, None, None, "0.002", AdmittanceStatus.BAD_DT),
    ],
)
def test_step_aligned_refusals_leave_the_state_unchanged(w, n, gp, dt, status):
    good_p = (2.5, 2.5, 500.0, 225.0, 270.0, 0.0)  # Table II
    good_o = (0.25, 0.25, 150.0, 100.0, 50.0, 50.0)
    adm = warmed_up()
    before = state(adm)
    w = np.array([1.0, 0.0, 0.0, 0.0, 0.1, 0.0]) if w is None else w
    n = np.array([0.0, 0.0, 1.0]) if n is None else n
    assert adm.step_aligned(w, n, good_p if gp is None else gp, good_o, dt) is status
    assert adm.status.refused
    assert_state_equal(state(adm), before)


@pytest.mark.parametrize(
    ("w", "n", "gp"),
    [
        (np.zeros(5), np.array([0.0, 0.0, 1.0]), (1.0,) * 6),
        (np.zeros(6), np.array([0.0, 1.0]), (1.0,) * 6),
        (np.zeros(6), np.zeros(3), (1.0,) * 6),
        (np.zeros(6), [0.0, 0.0, 1.0], (1.0,) * 6),
        (np.zeros(6), np.array([0.0, 0.0, 1.0]), (1.0,) * 5),
        (np.zeros(6), np.array([0.0, 0.0, 1.0]), 1.0),
    ],
)
def test_step_aligned_wrong_input_raises_value_error(w, n, gp):
    adm = warmed_up()
    before = state(adm)
    with pytest.raises(ValueError, match="step_aligned: wrench_error_base must be a"):
        adm.step_aligned(w, n, gp, (1.0,) * 6, DT)
    assert_state_equal(state(adm), before)


def test_compliant_pose_floats_equals_compliant_pose():
    # the loop's float path: x_c = x_d + x_e and q_c = q_e q_d, as compliant_pose's R_e R_d
    rng = np.random.default_rng(27)
    adm = Admittance()
    adm.reset(x_e=[0.01, -0.02, 0.005], R_e=Rotation.from_rotvec([0.2, -0.1, 0.3]).as_matrix())
    for _ in range(50):
        w = np.concatenate([rng.normal(size=3) * 10.0, rng.normal(size=3)])
        assert adm.step_aligned(w, rng.normal(size=3), random_axis_gains(rng),
                                random_axis_gains(rng), DT) is AdmittanceStatus.OK
        R_d = Rotation.random(random_state=rng)
        p_d = rng.normal(size=3)
        x, y, z, w_ = R_d.as_quat()
        px, py, pz, q_c = adm.compliant_pose_floats(*p_d, (w_, x, y, z))
        p_ref, R_ref = adm.compliant_pose(p_d, R_d.as_matrix())
        np.testing.assert_allclose([px, py, pz], p_ref, atol=1e-15)
        qw, qx, qy, qz = q_c
        np.testing.assert_allclose(Rotation.from_quat([qx, qy, qz, qw]).as_matrix(), R_ref,
                                   atol=1e-14)
