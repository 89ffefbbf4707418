"""The position admittance, eq. 16, against closed-form mass-spring-damper solutions,
``scipy.linalg.expm`` for the coupled case and ``scipy.integrate.solve_ivp`` for time-varying
gains."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from tests.admittance._support import (
    DT,
    I3,
    Z3,
    msd_step,
    run_position,
    spd,
)
from ur_surface.admittance import Admittance
from ur_surface.config import ControllerConfig
from ur_surface.geometry import align_gain_matrix


@pytest.mark.parametrize(
    ("m", "d", "k"),
    [(2.5, 20.0, 270.0), (2.5, 500.0, 270.0), (1.0, 2.0 * math.sqrt(270.0), 270.0)],
    ids=["underdamped", "table-II-overdamped", "critical"],
)
def test_1dof_step_response_matches_the_analytic_solution_within_1_percent(m, d, k):
    f = 5.0
    steps = 2500  # 5 s
    adm = Admittance()
    xs = run_position(adm, np.array([f, 0.0, 0.0]), m * I3, d * I3, k * I3, steps)
    t = np.arange(1, steps + 1) * DT
    exact = msd_step(m, d, k, f, t)
    err = np.max(np.abs(xs[:, 0] - exact))
    assert err <= 0.01 * f / k, f"max error {err / (f / k):.2%} of the static deflection"
    np.testing.assert_array_equal(xs[:, 1:], 0.0)  # decoupled axes stay at rest
    # velocity too (the rate state of the trapezoidal rule)
    assert adm.xd_e[0] == pytest.approx(float(np.gradient(exact, t)[-1]), abs=1e-3 * f / k)


def test_step_response_error_is_second_order_in_dt():
    # the trapezoidal rule: halving dt divides the error by ~4
    m, d, k, f = 2.5, 20.0, 270.0, 5.0
    errs = []
    for dt in (0.008, 0.004):
        steps = round(2.0 / dt)
        xs = run_position(Admittance(), np.array([f, 0, 0]), m * I3, d * I3, k * I3, steps, dt)
        exact = msd_step(m, d, k, f, np.arange(1, steps + 1) * dt)
        errs.append(np.max(np.abs(xs[:, 0] - exact)))
    assert 3.0 < errs[0] / errs[1] < 5.0


def test_zero_stiffness_gives_the_steady_velocity_f_over_d():
    adm = Admittance()
    f = np.array([0.0, 0.0, -10.0])
    run_position(adm, f, 2.5 * I3, 225.0 * I3, Z3, 2000)  # 4 s >> m/d = 11 ms
    np.testing.assert_allclose(adm.xd_e, f / 225.0, rtol=1e-9, atol=1e-15)


def test_zero_stiffness_with_full_damping_gives_d_inverse_f():
    rng = np.random.default_rng(21)
    M, D = spd(rng, 2.5), spd(rng, 200.0)
    f = rng.normal(size=3) * 10.0
    adm = Admittance()
    xs = run_position(adm, f, M, D, Z3, 1500)
    v = np.linalg.solve(D, f)
    np.testing.assert_allclose(adm.xd_e, v, rtol=1e-8)
    np.testing.assert_allclose(xs[-1] - xs[-2], v * DT, rtol=1e-8)


def test_coupled_full_3x3_gains_match_the_matrix_exponential():
    rng = np.random.default_rng(22)
    M, D, K = spd(rng, 2.5), spd(rng, 60.0), spd(rng, 270.0)
    M[0, 1] = M[1, 0] = M[0, 1] + 0.2  # still SPD, visibly coupled
    assert np.all(np.linalg.eigvalsh(M) > 0)
    f = np.array([3.0, -2.0, 5.0])
    x0, v0 = np.array([0.01, -0.02, 0.005]), np.array([0.05, 0.0, -0.1])
    # exact solution of z' = A z + b (b constant), by the augmented matrix exponential
    Minv = np.linalg.inv(M)
    A = np.zeros((7, 7))
    A[:3, 3:6] = I3
    A[3:6, :3] = -Minv @ K
    A[3:6, 3:6] = -Minv @ D
    A[3:6, 6] = Minv @ f
    z0 = np.concatenate([x0, v0, [1.0]])
    adm = Admittance()
    adm.reset(x_e=x0, xd_e=v0)
    steps = 1000
    xs = run_position(adm, f, M, D, K, steps)
    step_map = expm(A * DT)
    z = z0
    scale = np.abs(np.linalg.solve(K, f)).max()
    worst = 0.0
    for k in range(steps):
        z = step_map @ z
        worst = max(worst, float(np.abs(xs[k] - z[:3]).max()))
    assert worst < 1e-3 * scale
    np.testing.assert_allclose(adm.xd_e, z[3:6], atol=1e-3 * scale / 0.1)


def test_each_step_uses_the_documented_trapezoidal_rule_with_that_ticks_gains():
    # gains changing every tick: every step must use exactly the matrices passed with it
    rng = np.random.default_rng(23)
    adm = Admittance()
    x, v = np.zeros(3), np.zeros(3)
    for _ in range(200):
        M, D, K = spd(rng, 2.5), spd(rng, 200.0), spd(rng, 270.0) * rng.uniform(0, 1)
        f = rng.normal(size=3) * 10.0
        h = rng.uniform(0.001, 0.004)
        adm.step(np.concatenate([f, rng.normal(size=3)]), M, D, K, I3, I3, Z3, h)
        S = M + h / 2 * D + h * h / 4 * K
        v1 = np.linalg.solve(S, (M - h / 2 * D - h * h / 4 * K) @ v + h * (f - K @ x))
        x, v = x + h / 2 * (v + v1), v1
        np.testing.assert_allclose(adm.x_e, x, rtol=1e-10, atol=1e-15)
        np.testing.assert_allclose(adm.xd_e, v, rtol=1e-10, atol=1e-15)


def test_gains_realigned_every_tick_to_a_turning_normal_follow_the_continuous_dynamics():
    # Table II position gains re-aligned each tick (Algorithm 2) to a normal turning at
    # 0.5 rad/s, with a force pressing along -n: compared with the continuous-time system
    cfg = ControllerConfig().position
    k_free, k_contact = cfg.k_free, 500.0  # a normal stiffness: settles in ~0.5 s
    omega = 0.5

    def normal(t):
        return np.array([math.sin(omega * t), 0.0, math.cos(omega * t)])

    def gains(t):
        n = normal(t)
        return (align_gain_matrix(n, cfg.m_free, cfg.m_contact),
                align_gain_matrix(n, cfg.d_free, cfg.d_contact),
                align_gain_matrix(n, k_free, k_contact))

    def force(t):
        return -10.0 * normal(t) + np.array([0.0, 2.0 * math.sin(3.0 * t), 0.0])

    def rhs(t, y):
        M, D, K = gains(t)
        return np.concatenate([y[3:], np.linalg.solve(M, force(t) - D @ y[3:] - K @ y[:3])])

    T = 4.0
    steps = round(T / DT)
    t_eval = np.arange(1, steps + 1) * DT
    ref = solve_ivp(rhs, (0.0, T), np.zeros(6), t_eval=t_eval, rtol=1e-10, atol=1e-12).y
    adm = Admittance()
    worst = 0.0
    for k in range(steps):
        t_mid = (k + 0.5) * DT  # gains and force sampled once per tick (held over it)
        M, D, K = gains(t_mid)
        adm.step(np.concatenate([force(t_mid), np.zeros(3)]), M, D, K, I3, I3, Z3, DT)
        worst = max(worst, float(np.abs(adm.x_e - ref[:3, k]).max()))
    assert worst < 0.01 * 10.0 / k_contact, worst  # 1 % of the normal static deflection
    # the offset really turned with the normal (a check that the test exercises the coupling)
    assert abs(float(adm.x_e[0])) > 0.2 * 10.0 / k_contact
