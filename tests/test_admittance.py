"""Tests of ur_surface.admittance: eq. 16 (position) and the quaternion orientation admittance.

References are independent of the module's integrator: closed-form mass-spring-damper
solutions, ``scipy.linalg.expm`` for the linear coupled case and ``scipy.integrate.solve_ivp``
for the nonlinear quaternion dynamics and the time-varying gains.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from ur_surface.admittance import Admittance, AdmittanceStatus, wrench_error
from ur_surface.config import ControllerConfig, load_config
from ur_surface.geometry import align_gain_matrix, skew

DT = 0.002  #: [s] 500 Hz
I3 = np.eye(3)
Z3 = np.zeros((3, 3))
PAPER_YAML = Path(__file__).resolve().parents[1] / "config" / "paper.yaml"


def spd(rng, scale):
    """A random symmetric positive definite (3, 3) matrix with eigenvalues ~ scale."""
    A = rng.normal(size=(3, 3))
    return scale * (A @ A.T / 3.0 + 0.3 * I3)


def run_position(adm, f, M, D, K, steps, dt=DT):
    """Step with a constant force (zero torque, unit orientation gains); (steps, 3) x_e."""
    w = np.concatenate([f, np.zeros(3)])
    xs = np.empty((steps, 3))
    for k in range(steps):
        assert adm.step(w, M, D, K, I3, I3, Z3, dt) is AdmittanceStatus.OK
        xs[k] = adm.x_e
    return xs


def msd_step(m, d, k, f, t):
    """Closed-form x(t) of m x'' + d x' + k x = f, x(0) = x'(0) = 0, k > 0."""
    wn = math.sqrt(k / m)
    zeta = d / (2.0 * math.sqrt(k * m))
    xs = f / k
    if zeta < 1.0:
        wd = wn * math.sqrt(1.0 - zeta**2)
        decay = np.exp(-zeta * wn * t)
        return xs * (1.0 - decay * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t)))
    if zeta > 1.0:
        r = wn * math.sqrt(zeta**2 - 1.0)
        s1, s2 = -zeta * wn + r, -zeta * wn - r
        return xs * (1.0 + (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s1 - s2))
    return xs * (1.0 - (1.0 + wn * t) * np.exp(-wn * t))


def table_ii(controller: ControllerConfig, n: np.ndarray):
    """Table II gains aligned to ``n`` by Algorithm 2: (Mp, Dp, Kp, Mo, Do, Ko)."""
    out = []
    for g in (controller.position, controller.orientation):
        out += [
            align_gain_matrix(n, g.m_free, g.m_contact),
            align_gain_matrix(n, g.d_free, g.d_contact),
            align_gain_matrix(n, g.k_free, g.k_contact),
        ]
    return tuple(out)


def state(adm):
    return [a.copy() for a in (adm.x_e, adm.xd_e, adm.q_e, adm.omega_e, adm.R_e)]


def assert_state_equal(a, b):
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


# --- sign convention ------------------------------------------------------------------------


def test_wrench_error_is_zero_in_steady_contact_and_pushes_into_the_surface_otherwise():
    n = np.array([0.0, 0.0, 1.0])  # a table, outward normal up; the tool presses down
    f_d = -10.0 * n
    pressed = np.array([0.0, 0.0, 10.0, 0.1, -0.2, 0.3])  # the table pushes the tool up
    w = wrench_error(pressed, f_d)
    np.testing.assert_array_equal(w, [0.0, 0.0, 0.0, 0.1, -0.2, 0.3])
    adm = Admittance()
    light = wrench_error(np.array([0.0, 0.0, 4.0, 0.0, 0.0, 0.0]), f_d)  # 4 N < 10 N
    for _ in range(50):
        adm.step(light, 2.5 * I3, 225.0 * I3, Z3, I3, I3, Z3, DT)
    assert adm.x_e[2] < 0.0  # too little force: the compliant frame moves into the surface
    np.testing.assert_array_equal(adm.x_e[:2], 0.0)


def test_wrench_error_writes_into_out():
    out = np.full(6, np.nan)
    res = wrench_error(np.arange(6.0), np.array([1.0, 1.0, 1.0]), out=out)
    assert res is out
    np.testing.assert_array_equal(out, [1.0, 2.0, 3.0, 3.0, 4.0, 5.0])


# --- position, eq. 16 -----------------------------------------------------------------------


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


# --- orientation (Caccavale et al., ref. [21]) ----------------------------------------------


def orientation_rhs(Mo, Do, Ko, mu):
    """Continuous quaternion admittance, base frame: ``dq/dt = 1/2 (omega, 0) * q``."""

    def rhs(t, y):
        eps, eta, w = y[:3], y[3], y[4:]
        E = eta * I3 - skew(eps)
        wd = np.linalg.solve(Mo, mu - Do @ w - 2.0 * E.T @ Ko @ eps)
        return np.concatenate([0.5 * E @ w, [-0.5 * eps @ w], wd])

    return rhs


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


def large_angle_error(dt):
    """Worst angle [rad] between the stepped and the continuous orientation over 3 s."""
    rng = np.random.default_rng(24)
    Mo, Do, Ko = spd(rng, 0.25), spd(rng, 3.0), spd(rng, 50.0)
    mu = np.array([0.5, -0.3, 0.2])
    R0 = Rotation.from_rotvec([0.8, -0.6, 0.5])  # 64 deg
    w0 = np.array([0.5, 0.2, -1.0])
    T = 3.0
    t_eval = np.arange(1, round(T / dt) + 1) * dt
    y0 = np.concatenate([R0.as_quat(), w0])
    ref = solve_ivp(orientation_rhs(Mo, Do, Ko, mu), (0.0, T), y0, t_eval=t_eval,
                    method="DOP853", rtol=1e-11, atol=1e-12).y
    adm = Admittance()
    adm.reset(R_e=R0.as_matrix(), omega_e=w0)
    w = np.concatenate([np.zeros(3), mu])
    worst = 0.0
    for k in range(len(t_eval)):
        adm.step(w, I3, I3, Z3, Mo, Do, Ko, dt)
        dq = Rotation.from_quat(ref[:4, k]).inv() * Rotation.from_quat(adm.q_e)
        worst = max(worst, dq.magnitude())
    final = (Rotation.from_quat(ref[:4, -1]).inv() * Rotation.from_quat(adm.q_e)).magnitude()
    return worst, final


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


# --- Table II at 500 Hz ---------------------------------------------------------------------


def transition_matrix(step_fn, dim):
    """Columns = the response of a linear zero-input step to each unit state."""
    return np.column_stack([step_fn(e) for e in np.eye(dim)])


def tustin_poles(M, D, K, dt):
    """Discrete poles of the trapezoidal rule, ``(1 + h p/2) / (1 - h p/2)``, from the
    continuous poles ``p`` of ``M x'' + D x' + K x = 0``."""
    A = np.block([[Z3, I3], [-np.linalg.solve(M, K), -np.linalg.solve(M, D)]])
    p = np.linalg.eigvals(A)
    return (1.0 + dt * p / 2.0) / (1.0 - dt * p / 2.0)


def sorted_poles(z):
    return z[np.lexsort((np.round(z.imag, 9), np.round(z.real, 9)))]


@pytest.mark.parametrize("source", ["defaults", "paper.yaml"])
@pytest.mark.parametrize("rate", [500.0, 125.0])
def test_table_ii_gains_are_stable(source, rate):
    ctrl = ControllerConfig() if source == "defaults" else load_config(PAPER_YAML).controller
    assert ctrl.position.k_free == 270.0 and ctrl.position.d_contact == 225.0  # Table II
    dt = 1.0 / rate
    n = np.array([0.3, 0.4, 0.866])
    n /= np.linalg.norm(n)
    Mp, Dp, Kp, Mo, Do, Ko = table_ii(ctrl, n)

    def pos_step(z):
        adm = Admittance()
        adm.reset(x_e=z[:3], xd_e=z[3:])
        adm.step(np.zeros(6), Mp, Dp, Kp, Mo, Do, Ko, dt)
        return np.concatenate([adm.x_e, adm.xd_e])

    def ori_step(z, s=1e-7):  # linearised about rest by a small perturbation
        adm = Admittance()
        adm.reset(R_e=Rotation.from_rotvec(s * z[:3]).as_matrix(), omega_e=s * z[3:])
        adm.step(np.zeros(6), Mp, Dp, Kp, Mo, Do, Ko, dt)
        return np.concatenate([Rotation.from_quat(adm.q_e).as_rotvec(), adm.omega_e]) / s

    z_pos = np.linalg.eigvals(transition_matrix(pos_step, 6))
    z_ori = np.linalg.eigvals(transition_matrix(ori_step, 6))
    # the step's poles are the trapezoidal map of the continuous ones (A-stable)
    np.testing.assert_allclose(sorted_poles(z_pos), sorted_poles(tustin_poles(Mp, Dp, Kp, dt)),
                               atol=1e-9)
    np.testing.assert_allclose(sorted_poles(z_ori), sorted_poles(tustin_poles(Mo, Do, Ko, dt)),
                               atol=1e-6)
    # k_contact = 0: one pole at 1 (the position along n integrates the velocity: pure force
    # control); all others strictly inside the unit circle
    mags = np.sort(np.abs(z_pos))
    assert mags[-1] == pytest.approx(1.0, abs=1e-12)
    assert mags[-2] < 1.0
    assert np.abs(z_ori).max() < 1.0

    # and a simulated disturbance: a 1 s wrench pulse, then 40 s of decay (the slowest pole,
    # orientation k_free / d_free, is 1/3 per second)
    adm = Admittance()
    pulse = np.array([20.0, -10.0, 15.0, 2.0, -1.0, 3.0])
    peak_v = peak_w = 0.0
    for k in range(round(41.0 / dt)):
        w = pulse if k * dt < 1.0 else np.zeros(6)
        assert adm.step(w, Mp, Dp, Kp, Mo, Do, Ko, dt) is AdmittanceStatus.OK
        peak_v = max(peak_v, float(np.abs(adm.xd_e).max()))
        peak_w = max(peak_w, float(np.abs(adm.omega_e).max()))
    assert peak_v < 0.2 and peak_w < 0.1  # [m/s], [rad/s]: no overshoot blow-up
    assert np.abs(adm.xd_e).max() < 1e-6 * peak_v
    assert np.abs(adm.omega_e).max() < 1e-6 * peak_w
    assert Rotation.from_quat(adm.q_e).magnitude() < 1e-6
    assert np.abs(adm.x_e - (adm.x_e @ n) * n).max() < 1e-9  # only the free normal offset left


# --- refusals and shapes --------------------------------------------------------------------


def warmed_up():
    adm = Admittance()
    w = np.array([1.0, -2.0, 0.5, 0.1, 0.2, -0.1])
    for _ in range(20):
        adm.step(w, 2.5 * I3, 50.0 * I3, 270.0 * I3, 0.25 * I3, 5.0 * I3, 50.0 * I3, DT)
    return adm


GOOD = (np.zeros(6), 2.5 * I3, 50.0 * I3, 270.0 * I3, 0.25 * I3, 5.0 * I3, 50.0 * I3)


def with_value(index, row, col, value):
    args = [a.copy() for a in GOOD]
    if index == 0:
        args[0][row] = value
    else:
        args[index][row, col] = value
    return args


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


# --- step_aligned: the same step for Algorithm-2 gains ------------------------------------------


def random_axis_gains(rng):
    """(m_f, m_c, d_f, d_c, k_f, k_c) with positive masses and dampings, k >= 0."""
    m = rng.uniform(0.1, 3.0, 2)
    d = rng.uniform(1.0, 500.0, 2)
    k = rng.uniform(0.0, 300.0, 2) * rng.integers(0, 2, 2)  # some zero stiffness
    return (m[0], m[1], d[0], d[1], k[0], k[1])


def aligned_matrices(n, g):
    mf, mc, df, dc, kf, kc = g
    return (align_gain_matrix(n, mf, mc), align_gain_matrix(n, df, dc),
            align_gain_matrix(n, kf, kc))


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
