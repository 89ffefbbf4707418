"""The micro-benchmark cases of ``tools/bench.py``: a registry and the per-tick functions.

Every case is a function ``setup(calls) -> fn`` registered with :func:`case`; ``fn(i)`` is the
i-th call, timed alone by ``bench.py``. Inputs are prepared once (pools of :data:`POOL` values
cycled by ``i & 1023``), so nothing is built per call. The groups: ``geometry.*`` (the
hot-path functions of :mod:`ur_surface.geometry`, each writing into a preallocated ``out``),
``scipy.*`` (the ``scipy.spatial.transform.Rotation`` equivalents; :data:`BASELINE` is the
run's baseline), ``estimator.<name>``, ``admittance.*`` and ``controller.*``. The whole tick
(``tick``, ``live.tick``, ``driver.bench``) is registered by ``bench_tick.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ur_surface import geometry as g
from ur_surface.admittance import Admittance, wrench_error
from ur_surface.config import ControllerConfig, EstimatorConfig
from ur_surface.controller import AdaptiveAdmittanceController
from ur_surface.estimators import ESTIMATORS, make_estimator

REPO = Path(__file__).resolve().parents[1]
PAPER_YAML = REPO / "config" / "paper.yaml"
DT = 0.002  #: [s] 500 Hz
POOL = 1024  #: prepared inputs per case (cycled)
BASELINE = "scipy.rotvec->matrix"

#: a call of a case: ``fn(i)`` for the i-th call
Call = Callable[[int], object]


@dataclass(frozen=True)
class Case:
    name: str
    setup: Callable[[int], Call]  #: calls -> the function to time (prepared, not timed)
    doc: str
    scipy_equivalent: str | None = None  #: name of the scipy case doing the same work
    timer: Callable[[int], np.ndarray] | None = None  #: custom timing (returns ns per call)


CASES: dict[str, Case] = {}


def case(name: str, doc: str, scipy_equivalent: str | None = None):
    def register(setup: Callable[[int], Call]) -> Callable[[int], Call]:
        CASES[name] = Case(name, setup, doc, scipy_equivalent)
        return setup

    return register


# --- prepared inputs ------------------------------------------------------------------------

RNG = np.random.default_rng(20261213)
N_PLANE = Rotation.from_rotvec([0.3, -0.2, 0.1]).apply([0.0, 0.0, 1.0])  #: a tilted plane


def _units(n: int) -> list[np.ndarray]:
    v = RNG.normal(size=(n, 3))
    return list(v / np.linalg.norm(v, axis=1, keepdims=True))


def _rotvecs(n: int) -> list[np.ndarray]:
    return list(Rotation.random(n, random_state=RNG).as_rotvec())


def _quats(n: int) -> list[np.ndarray]:
    return list(Rotation.random(n, random_state=RNG).as_quat())


def _matrices(n: int) -> list[np.ndarray]:
    return list(Rotation.random(n, random_state=RNG).as_matrix())


def _circle_velocities(n: int) -> list[np.ndarray]:
    """Contact velocities [m/s] of the issue's circle (0.05 m, 0.5 Hz) in the tilted plane."""
    t1 = np.cross(N_PLANE, [1.0, 0.0, 0.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(N_PLANE, t1)
    w = 2.0 * math.pi * 0.5
    t = np.arange(n) * DT
    v = 0.05 * w * (-np.sin(w * t)[:, None] * t1 + np.cos(w * t)[:, None] * t2)
    return list(v + RNG.normal(size=v.shape) * 1e-3)


def _tangents(points: list[np.ndarray]) -> list[np.ndarray]:
    out = []
    for p in points:
        v = RNG.normal(size=3) * 0.1
        out.append(v - (v @ p) * p)
    return out


def _contact_samples(n: int):
    """Measured TCP poses / twists / wrenches of a tool pressing 10 N on a plane and circling
    on it (tool z along -n): pools for the controller cases."""
    R_tool = g.align_z_to_vector(-N_PLANE, np.eye(3))
    rv0 = Rotation.from_matrix(R_tool).as_rotvec()
    vel = _circle_velocities(n)
    poses, twists, wrenches = [], [], []
    for k in range(n):
        pose = np.concatenate([[0.45, 0.0, 0.2] + 0.05 * RNG.normal(size=3) * 0.01,
                               rv0 + RNG.normal(size=3) * 1e-3])
        twist = np.concatenate([vel[k], RNG.normal(size=3) * 1e-2])
        wrench = np.concatenate([10.0 * N_PLANE + RNG.normal(size=3) * 0.2,
                                 RNG.normal(size=3) * 0.02])
        poses.append(pose)
        twists.append(twist)
        wrenches.append(wrench)
    return poses, twists, wrenches, R_tool


def _table_ii_gains(n: np.ndarray) -> tuple[np.ndarray, ...]:
    ctrl = ControllerConfig()
    out = []
    for axis in (ctrl.position, ctrl.orientation):
        for free, contact in ((axis.m_free, axis.m_contact), (axis.d_free, axis.d_contact),
                              (axis.k_free, axis.k_contact)):
            out.append(g.align_gain_matrix(n, free, contact))
    return tuple(out)


# --- geometry -------------------------------------------------------------------------------


@case("geometry.skew", "S(w), eq. 3")
def _skew(calls):
    ws, out = _units(POOL), np.empty((3, 3))
    return lambda i: g.skew(ws[i & 1023], out)


@case("geometry.contact_point_velocity", "eq. 2, p_c_dot = p_e_dot + S(w) R_e e_r")
def _cpv(calls):
    twists = [RNG.normal(size=6) for _ in range(POOL)]
    Rs, e_r, out = _matrices(POOL), np.array([0.0, 0.0, 0.02]), np.empty(3)
    return lambda i: g.contact_point_velocity(twists[i & 1023], Rs[i & 1023], e_r, out)


@case("geometry.sphere_exp", "Exp_p(v) on S^2")
def _exp(calls):
    ps = _units(POOL)
    vs, out = _tangents(ps), np.empty(3)
    return lambda i: g.sphere_exp(ps[i & 1023], vs[i & 1023], out)


@case("geometry.sphere_log", "Log_p(q) on S^2")
def _log(calls):
    ps, qs, out = _units(POOL), _units(POOL), np.empty(3)
    return lambda i: g.sphere_log(ps[i & 1023], qs[i & 1023], out)


@case("geometry.sphere_distance", "angular error [rad]")
def _dist(calls):
    ps, qs = _units(POOL), _units(POOL)
    return lambda i: g.sphere_distance(ps[i & 1023], qs[i & 1023])


@case("geometry.align_z_to_vector", "Algorithm 1 (orientation to -n_hat)")
def _alg1(calls):
    zs, Rs, out = _units(POOL), _matrices(POOL), np.empty((3, 3))
    return lambda i: g.align_z_to_vector(zs[i & 1023], Rs[i & 1023], out)


@case("geometry.align_gain_matrix", "Algorithm 2 (one gain matrix)")
def _alg2(calls):
    ns, out = _units(POOL), np.empty((3, 3))
    return lambda i: g.align_gain_matrix(ns[i & 1023], 500.0, 225.0, out)


@case("geometry.quat_multiply", "Hamilton product", "scipy.quat_multiply")
def _qmul(calls):
    ps, qs, out = _quats(POOL), _quats(POOL), np.empty(4)
    return lambda i: g.quat_multiply(ps[i & 1023], qs[i & 1023], out)


@case("geometry.matrix_from_quat", "", "scipy.quat->matrix")
def _m_q(calls):
    qs, out = _quats(POOL), np.empty((3, 3))
    return lambda i: g.matrix_from_quat(qs[i & 1023], out)


@case("geometry.quat_from_matrix", "Shepperd", "scipy.matrix->quat")
def _q_m(calls):
    Rs, out = _matrices(POOL), np.empty(4)
    return lambda i: g.quat_from_matrix(Rs[i & 1023], out)


@case("geometry.matrix_from_rotvec", "Rodrigues", "scipy.rotvec->matrix")
def _m_rv(calls):
    rvs, out = _rotvecs(POOL), np.empty((3, 3))
    return lambda i: g.matrix_from_rotvec(rvs[i & 1023], out)


@case("geometry.rotvec_from_matrix", "", "scipy.matrix->rotvec")
def _rv_m(calls):
    Rs, out = _matrices(POOL), np.empty(3)
    return lambda i: g.rotvec_from_matrix(Rs[i & 1023], out)


@case("geometry.quat_from_rotvec", "", "scipy.rotvec->quat")
def _q_rv(calls):
    rvs, out = _rotvecs(POOL), np.empty(4)
    return lambda i: g.quat_from_rotvec(rvs[i & 1023], out)


@case("geometry.rotvec_from_quat", "", "scipy.quat->rotvec")
def _rv_q(calls):
    qs, out = _quats(POOL), np.empty(3)
    return lambda i: g.rotvec_from_quat(qs[i & 1023], out)


# --- scipy equivalents (the baseline) -------------------------------------------------------


@case(BASELINE, "Rotation.from_rotvec(rv).as_matrix() (the run's baseline)")
def _s_m_rv(calls):
    rvs = _rotvecs(POOL)
    return lambda i: Rotation.from_rotvec(rvs[i & 1023]).as_matrix()


@case("scipy.matrix->rotvec", "Rotation.from_matrix(R).as_rotvec()")
def _s_rv_m(calls):
    Rs = _matrices(POOL)
    return lambda i: Rotation.from_matrix(Rs[i & 1023]).as_rotvec()


@case("scipy.quat_multiply", "(Rotation.from_quat(p) * Rotation.from_quat(q)).as_quat()")
def _s_qmul(calls):
    ps, qs = _quats(POOL), _quats(POOL)
    return lambda i: (Rotation.from_quat(ps[i & 1023]) * Rotation.from_quat(qs[i & 1023])).as_quat()


@case("scipy.quat->matrix", "Rotation.from_quat(q).as_matrix()")
def _s_m_q(calls):
    qs = _quats(POOL)
    return lambda i: Rotation.from_quat(qs[i & 1023]).as_matrix()


@case("scipy.matrix->quat", "Rotation.from_matrix(R).as_quat()")
def _s_q_m(calls):
    Rs = _matrices(POOL)
    return lambda i: Rotation.from_matrix(Rs[i & 1023]).as_quat()


@case("scipy.rotvec->quat", "Rotation.from_rotvec(rv).as_quat()")
def _s_q_rv(calls):
    rvs = _rotvecs(POOL)
    return lambda i: Rotation.from_rotvec(rvs[i & 1023]).as_quat()


@case("scipy.quat->rotvec", "Rotation.from_quat(q).as_rotvec()")
def _s_rv_q(calls):
    qs = _quats(POOL)
    return lambda i: Rotation.from_quat(qs[i & 1023]).as_rotvec()


# --- estimators, admittance, controller -----------------------------------------------------


def _estimator_case(name: str) -> Callable[[int], Call]:
    def setup(calls):
        n0 = Rotation.from_rotvec([0.4, 0.2, 0.0]).apply(N_PLANE)  # ~25 deg off
        est = make_estimator(name, initial_normal=n0)  # Table I defaults
        vs = _circle_velocities(POOL)
        update = est.update
        if est.uses_force:  # 10 N along the plane's normal, 0.5 N of friction against v
            fs = [10.0 * N_PLANE - 5.0 * v for v in vs]
            return lambda i: update(vs[i & 1023], DT, fs[i & 1023])
        return lambda i: update(vs[i & 1023], DT)

    return setup


for _name in ESTIMATORS:
    case(f"estimator.{_name}", f"{_name}.update(v, dt[, f]), Table I defaults")(
        _estimator_case(_name)
    )


@case("admittance.wrench_error", "[f_d + w[:3], w[3:]] into out")
def _werr(calls):
    ws = [RNG.normal(size=6) for _ in range(POOL)]
    f_d, out = -10.0 * N_PLANE, np.empty(6)
    return lambda i: wrench_error(ws[i & 1023], f_d, out)


@case("admittance.step", "eq. 16 + quaternion orientation, Table II gains (full 3x3)")
def _adm(calls):
    adm = Admittance()
    gains = _table_ii_gains(N_PLANE)
    ws = [np.concatenate([RNG.normal(size=3), RNG.normal(size=3) * 0.1]) for _ in range(POOL)]
    step = adm.step
    return lambda i: step(ws[i & 1023], *gains, DT)


@case("admittance.step_aligned", "the same step for Algorithm-2 gains (12 floats + n_hat)")
def _adm_aligned(calls):
    adm = Admittance()
    ctrl = ControllerConfig()
    gp, go = ((a.m_free, a.m_contact, a.d_free, a.d_contact, a.k_free, a.k_contact)
              for a in (ctrl.position, ctrl.orientation))
    ws = [np.concatenate([RNG.normal(size=3), RNG.normal(size=3) * 0.1]) for _ in range(POOL)]
    ns = [N_PLANE.copy() for _ in range(POOL)]
    step = adm.step_aligned
    return lambda i: step(ws[i & 1023], ns[i & 1023], gp, go, DT)


def _controller(estimator: str = "rgd"):
    ctrl = AdaptiveAdmittanceController(ControllerConfig(), EstimatorConfig(name=estimator))
    poses, twists, wrenches, R_tool = _contact_samples(POOL)
    ctrl.reset(poses[0], R_ref_base=R_tool, initial_normal=N_PLANE)
    p_ds = [p[:3].copy() for p in poses]
    return ctrl, poses, twists, wrenches, R_tool, p_ds


@case("controller.contact_velocity", "eq. 2 from the measured pose and twist")
def _c_cv(calls):
    ctrl, poses, twists, *_ = _controller()
    return lambda i: ctrl.contact_velocity(poses[i & 1023], twists[i & 1023])


@case("controller.estimate", "estimator update through the controller (rgd)")
def _c_est(calls):
    ctrl = _controller()[0]
    vs = _circle_velocities(POOL)
    return lambda i: ctrl.estimate(vs[i & 1023], DT, True)


@case("controller.align", "Algorithm 1 + Algorithm 2 for the non-isotropic gains")
def _c_align(calls):
    ctrl, _, _, _, R_tool, _ = _controller()
    return lambda i: ctrl.align(R_tool)


@case("controller.admit", "wrench error + admittance step + compliant pose (6,) out")
def _c_admit(calls):
    ctrl, _, _, wrenches, _, p_ds = _controller()
    out = np.empty(6)
    return lambda i: ctrl.admit(p_ds[i & 1023], wrenches[i & 1023], 10.0, DT, out)


@case("controller.step", "the four steps: eq. 2, estimate (rgd), Alg. 1-2, admit")
def _c_step(calls):
    ctrl, poses, twists, wrenches, R_tool, p_ds = _controller()
    out = np.empty(6)
    step = ctrl.step
    return lambda i: step(poses[i & 1023], twists[i & 1023], wrenches[i & 1023], p_ds[i & 1023],
                          R_tool, 10.0, DT, out)
