"""The quaternion orientation admittance (Caccavale et al., ref. [21]) against the continuous
quaternion dynamics (``scipy.integrate.solve_ivp``) and closed-form rest angles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.admittance._support import (
    DT,
    I3,
    PAPER_YAML,
    Z3,
    large_angle_error,
    msd_step,
    table_ii,
)
from ur_surface.admittance import Admittance, AdmittanceStatus
from ur_surface.config import load_config


def test_orientation_converges_to_the_commanded_one_without_torque():
    ctrl = load_config(PAPER_YAML).controller
    n = np.array([0.2, -0.3, 0.93])
    n /= np.linalg.norm(n)
    Mp, Dp, Kp, Mo, Do, Ko = table_ii(ctrl, n)
    adm = Admittance()
    R0 = Rotation.from_rotvec([0.5, -0.4, 0.3])  # 40 deg off
    adm.reset(R_e=R0.as_matrix(), omega_e=[0.3, 0.0, -0.2])
    zero = np.zeros(6)
    # Table II's slowest orientation pole is k_free / d_free = 1/3 per second: 60 s
    for _ in range(round(60.0 / DT)):
        assert adm.step(zero, Mp, Dp, Kp, Mo, Do, Ko, DT) is AdmittanceStatus.OK
    assert Rotation.from_quat(adm.q_e).magnitude() < 1e-6
    assert np.abs(adm.omega_e).max() < 1e-6
    R_d = Rotation.from_rotvec([3.0, 0.1, 0.0]).as_matrix()
    _, R_c = adm.compliant_pose(np.zeros(3), R_d)
    np.testing.assert_allclose(R_c, R_d, atol=1e-6)


def test_large_angle_orientation_matches_the_continuous_quaternion_dynamics():
    worst, final = large_angle_error(DT)
    # the stiffness is linearised within a step (module docstring): first order in dt at
    # large angles (6.7e-3 rad here, 64 deg off with coupled gains), exact at rest
    assert worst < 1e-2
    assert final < 1e-4
    coarse, _ = large_angle_error(2 * DT)
    assert coarse / worst > 1.8  # converges (at least first order)


@pytest.mark.parametrize("mu", [1.0, 20.0, 45.0])
def test_orientation_rest_angle_under_constant_torque_is_arcsin_mu_over_k(mu):
    # quaternion stiffness 2 E^T K eps with K = k I is k sin(theta) about the axis
    k = 50.0
    adm = Admittance()
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    w = np.concatenate([np.zeros(3), mu * axis])
    for _ in range(round(4.0 / DT)):
        adm.step(w, I3, I3, Z3, 0.25 * I3, 2.0 * I3, k * I3, DT)
    rv = Rotation.from_quat(adm.q_e).as_rotvec()
    assert np.linalg.norm(rv) == pytest.approx(math.asin(mu / k), rel=1e-6)
    np.testing.assert_allclose(rv / np.linalg.norm(rv), axis, atol=1e-9)


def test_small_angle_orientation_step_is_the_1dof_solution_within_1_percent():
    m, d, k, mu = 0.25, 5.0, 50.0, 0.05  # 1 mrad static deflection: linear regime
    adm = Admittance()
    steps = 1500
    w = np.array([0.0, 0.0, 0.0, 0.0, mu, 0.0])
    angle = np.empty(steps)
    for i in range(steps):
        adm.step(w, I3, I3, Z3, m * I3, d * I3, k * I3, DT)
        angle[i] = Rotation.from_quat(adm.q_e).as_rotvec()[1]
    exact = msd_step(m, d, k, mu, np.arange(1, steps + 1) * DT)
    assert np.max(np.abs(angle - exact)) <= 0.01 * mu / k


def test_quaternion_stays_continuous_through_several_turns():
    # constant torque, no stiffness: the offset spins up past pi several times; the quaternion
    # must move continuously (no flip to -q), and match the integrated angle
    adm = Admittance()
    axis = np.array([0.0, 0.6, 0.8])
    m, d, mu = 0.25, 0.5, 2.0
    w = np.concatenate([np.zeros(3), mu * axis])
    prev = adm.q_e.copy()
    etas = []
    angle = 0.0
    for _ in range(round(6.0 / DT)):
        w_before = adm.omega_e @ axis
        adm.step(w, I3, I3, Z3, m * I3, d * I3, Z3, DT)
        angle += 0.5 * DT * (w_before + adm.omega_e @ axis)
        q = adm.q_e.copy()
        assert q @ prev > 0.99  # consecutive quaternions stay in the same hemisphere
        np.testing.assert_allclose(adm.R_e, Rotation.from_quat(q).as_matrix(), atol=1e-12)
        etas.append(q[3])
        prev = q
    assert angle > 6 * math.pi  # three turns
    assert min(etas) < -0.99 and max(etas) > 0.99  # eta went through both signs smoothly
    expected = Rotation.from_rotvec(angle * axis)
    assert (expected.inv() * Rotation.from_quat(adm.q_e)).magnitude() < 1e-9


def test_elastic_torque_brings_a_past_pi_offset_back_the_short_way():
    # an offset of 200 deg about z is -160 deg: the stiffness turns it on to 360 deg (= 0),
    # the shorter way, whichever sign the quaternion has
    adm = Admittance()
    adm.reset(R_e=Rotation.from_rotvec([0.0, 0.0, math.radians(200.0)]).as_matrix())
    angles = []
    for _ in range(round(3.0 / DT)):
        adm.step(np.zeros(6), I3, I3, Z3, 0.25 * I3, 10.0 * I3, 50.0 * I3, DT)
        angles.append(Rotation.from_quat(adm.q_e).as_rotvec()[2])
    assert angles[0] < -math.radians(159.0)
    assert np.all(np.diff(angles) > -1e-12)  # monotonic towards 0 from the negative side
    assert abs(angles[-1]) < 1e-3
