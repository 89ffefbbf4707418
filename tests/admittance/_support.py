"""Shared helpers of the admittance tests."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from ur_surface.admittance import Admittance, AdmittanceStatus
from ur_surface.config import ControllerConfig
from ur_surface.geometry import align_gain_matrix, skew

DT = 0.002  #: [s] 500 Hz


I3 = np.eye(3)


Z3 = np.zeros((3, 3))


PAPER_YAML = Path(__file__).resolve().parents[2] / "config" / "paper.yaml"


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


def orientation_rhs(Mo, Do, Ko, mu):
    """Continuous quaternion admittance, base frame: ``dq/dt = 1/2 (omega, 0) * q``."""

    def rhs(t, y):
        eps, eta, w = y[:3], y[3], y[4:]
        E = eta * I3 - skew(eps)
        wd = np.linalg.solve(Mo, mu - Do @ w - 2.0 * E.T @ Ko @ eps)
        return np.concatenate([0.5 * E @ w, [-0.5 * eps @ w], wd])

    return rhs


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
