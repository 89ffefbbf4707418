"""Microseconds per call of the per-tick code: median and p99 over ``--calls`` calls per case.

    /work/venv/bin/python tools/bench.py                      # every case, 100 000 calls each
    /work/venv/bin/python tools/bench.py --only tick          # the whole servo-loop tick only
    /work/venv/bin/python tools/bench.py --only tick --repeat 5   # issue 3's figure (see below)
    /work/venv/bin/python tools/bench.py --only tick --repeat 5 --estimator fusion  # issue 10
    /work/venv/bin/python tools/bench.py --only estimator,admittance.step --calls 200000
    /work/venv/bin/python tools/bench.py --only tick,live.tick --repeat 5   # --live's cost
    /work/venv/bin/python tools/bench.py --list

Cases live in one registry (:data:`CASES`, see ``--list``); ``--only`` takes case names or
group prefixes (``geometry``, ``estimator``, ``controller``, ...), comma-separated:

- ``geometry.*``: the hot-path functions of :mod:`ur_surface.geometry` (eq. 2-3, the sphere,
  Algorithms 1-2, rotation conversions), each writing into a preallocated ``out``;
- ``scipy.*``: the ``scipy.spatial.transform.Rotation`` equivalents of the conversions;
  ``scipy.rotvec->matrix`` is the run's baseline and is always measured: every case is also
  printed as a multiple of it (``x scipy``), a figure that carries across machines better than
  microseconds on this shared 2-core box;
- ``estimator.<name>``: one :meth:`Estimator.update` of every registered estimator (Table I
  gains) on a circle in a tilted plane at 500 Hz;
- ``admittance.step``: one :meth:`Admittance.step` with Table II gains aligned to a normal
  (full matrices), ``admittance.step_aligned`` the same from the 12 gains and the normal;
- ``controller.*``: :class:`AdaptiveAdmittanceController`'s named steps and its whole ``step``;
- ``live.tick``: the same tick with the live view on (:mod:`ur_surface.live`: server on
  127.0.0.1, its thread publishing at 50 Hz, a Foxglove client subscribed in a child process);
  with ``tick`` selected too, each tick run is paired with a live.tick run (in alternating
  order) and the live view's cost is the median of the paired differences (issue 13 target:
  < 2 us on the median); the live thread's own CPU time per second is printed too;
- ``tick``: the whole servo-loop tick of the FOLLOW phase (``ur_surface.loop``: read, guard,
  eq. 2, force limits, estimate, path, Alg. 1-2, admittance, limits, servo_l, watchdog, log
  commit, period bookkeeping), run through :func:`ur_surface.loop.run_session` on an unpaced
  in-process driver (``BenchDriver``: the arm tracks every servoL target exactly, a flat surface
  pushes back with 5 kN/m) with the log writer thread running. The time between two calls of
  the loop's ``on_tick`` hook is one tick; ``driver.bench`` gives the share of the stand-in
  driver's own calls. Checked against the issue-3 target (median <= 50 us, p99 <= 150 us).

``--repeat R`` measures every case R times, each time right after the baseline, and keeps the
run with the lowest median (the least disturbed by the other tenants of this machine, as
``timeit`` keeps its best repeat); for the tick every run is printed (median, p99, the loop's
own ``compute_us`` and the baseline measured just before it), with how many of the R runs met
the target, and the target is judged on the kept run.

Each call is timed alone with ``time.perf_counter_ns`` (its own cost is printed as
``timer overhead``, included in every figure); inputs cycle through a prepared pool so that
values vary but nothing is built per call. The garbage collector is frozen and disabled while a
case runs, as the servo loop does while following.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import json
import math
import platform
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy
from scipy.spatial.transform import Rotation

from ur_surface import geometry as g
from ur_surface.admittance import Admittance, wrench_error
from ur_surface.config import ControllerConfig, EstimatorConfig, load_config
from ur_surface.controller import AdaptiveAdmittanceController
from ur_surface.drivers.base import Driver, RobotState, ServoSettings
from ur_surface.estimators import ESTIMATORS, make_estimator

REPO = Path(__file__).resolve().parents[1]
PAPER_YAML = REPO / "config" / "paper.yaml"
DT = 0.002  #: [s] 500 Hz
POOL = 1024  #: prepared inputs per case (cycled)
BASELINE = "scipy.rotvec->matrix"
TICK_TARGET_US = (50.0, 150.0)  #: issue 3: whole tick median, p99 [us]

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


# --- the whole servo-loop tick --------------------------------------------------------------


class BenchDriver(Driver):
    """An unpaced in-process stand-in arm for timing the loop (not a simulator).

    The TCP tracks every servoL target exactly (pose = last target; linear speed = its
    difference over one period, angular speed 0); a flat surface at ``surface_z`` [m] (outward
    normal +z) pushes back with ``stiffness`` [N/m] on penetration, reported as the wrench the
    environment exerts on the tool (UR's ``actual_TCP_force`` convention), plus F/T noise
    (0.05 N, 0.005 Nm; a prepared pool, so a live sensor is never bit-identical). Controller
    time advances one period per read. ``wait_period`` returns at once.
    """

    paced = False

    def __init__(self, servo: ServoSettings, surface_z: float, stiffness: float = 5000.0):
        super().__init__(servo)
        self._dt = servo.period
        self._z0 = surface_z
        self._k = stiffness
        self._t = 0.0
        self._pose = np.zeros(6)
        self._prev_xyz = (0.0, 0.0, 0.0)
        self._bias = 0.0
        rng = np.random.default_rng(7)
        noise = rng.normal(size=(4096, 6)) * [0.05, 0.05, 0.05, 0.005, 0.005, 0.005]
        self._noise = noise.tolist()  # rows as lists of floats: one cheap assignment a tick
        self._k_noise = 0

    def _read_state(self, out: RobotState) -> None:
        self._t += self._dt
        out.timestamp = self._t
        k = self._k_noise = (self._k_noise + 1) & 4095
        pose = self._pose
        out.tcp_pose_base[:] = pose
        x, y, z = pose[:3].tolist()
        px, py, pz = self._prev_xyz
        self._prev_xyz = (x, y, z)
        inv = 1.0 / self._dt
        out.tcp_speed_base[:] = ((x - px) * inv, (y - py) * inv, (z - pz) * inv, 0.0, 0.0, 0.0)
        f = self._noise[k]
        depth = self._z0 - z
        fz = f[2] + (self._k * depth if depth > 0.0 else 0.0) - self._bias
        out.tcp_force_base[:] = (f[0], f[1], fz, f[3], f[4], f[5])

    def _servo_l(self, target_pose_base: np.ndarray) -> bool:
        self._pose[:] = target_pose_base
        return True

    def _move_l(self, pose_base, speed, acceleration) -> bool:
        self._pose[:] = pose_base
        self._prev_xyz = tuple(float(c) for c in pose_base[:3])
        return True

    def _zero_ft_sensor(self) -> None:
        depth = self._z0 - float(self._pose[2])
        self._bias = self._k * depth if depth > 0.0 else 0.0

    def _wait_period(self, t_start: float) -> None:
        pass  # unpaced: the next tick starts at once

    def _servo_stop(self, deceleration: float) -> None:
        pass

    def _set_tcp(self, tcp_offset_flange) -> None:
        pass

    def _kick_watchdog(self) -> None:
        pass

    def _stop_script(self) -> None:
        pass

    def _disconnect(self) -> None:
        pass


@case("driver.bench", "BenchDriver's own per-tick calls (read_state, servo_l, watchdog)")
def _drv(calls):
    drv = BenchDriver(ServoSettings(), surface_z=0.21)
    drv.move_l(np.array([0.45, 0.0, 0.208, math.pi, 0.0, 0.0]))
    state, target = RobotState(), np.array([0.45, 0.0, 0.208, math.pi, 0.0, 0.0])

    def call(i):
        drv.init_period()
        drv.read_state(state)
        drv.servo_l(target)
        drv.kick_watchdog()
        drv.wait_period()

    return call


def time_tick(calls: int, live: bool = False) -> np.ndarray:
    """ns per FOLLOW tick of a real :func:`run_session` on :class:`BenchDriver`.

    ``live``: with the live view on (:mod:`ur_surface.live`: its server on 127.0.0.1, a free
    port, and its thread publishing at 50 Hz) and a Foxglove client subscribed to every topic
    in a child process (``tests/foxglove_client.py``), so messages are really encoded and sent.
    """
    from ur_surface.loop import run_session
    from ur_surface.phases import Phase

    period = 1.0 / 500.0
    with tempfile.TemporaryDirectory(prefix="ur_surface_bench_") as tmp:
        cfg = load_config(
            PAPER_YAML,
            [f"task.follow_duration={(calls + 1) * period}", "task.settle_duration=0.2",
             "task.retract_distance=0.0", f"log.directory={tmp}", "log.name=bench"],
            estimator=TICK_ESTIMATOR[0],
        )
        start_z = cfg.task.start_pose_base[2]
        driver = BenchDriver(cfg.robot.servo_settings(), surface_z=start_z - 0.003)
        stamps = np.zeros(calls + 2, dtype=np.int64)
        count = [0]
        clock = time.perf_counter_ns
        follow = Phase.FOLLOW

        def on_tick(loop) -> None:
            if loop.phase is follow:
                k = count[0]
                if k < len(stamps):
                    stamps[k] = clock()
                    count[0] = k + 1

        with _live_view(live) as view:
            on_start = None if view is None else view.attach_to_loop
            result = run_session(cfg, driver, on_tick=on_tick, on_start=on_start,
                                 handle_signals=False)
        if result.fault:
            raise RuntimeError(f"bench run failed: {result.message}")
        log = np.load(result.log_path)["ticks"]
        follow_rows = log["phase"] == int(Phase.FOLLOW)
        compute = log["compute_us"][follow_rows]
        TICK_EXTRA["compute_us"] = (float(np.median(compute)), float(np.percentile(compute, 99)))
        TICK_EXTRA["dropped_rows"] = result.dropped_rows
        TICK_EXTRA["rows"] = len(log)
        TICK_EXTRA["realtime"] = result.realtime
    n = count[0]
    return np.diff(stamps[:n])


class _LiveBench:
    """``live.tick``'s live view: server, publishing thread, a subscribed client process."""

    def __init__(self) -> None:
        import subprocess

        from ur_surface.live import LiveView

        self.view = LiveView("127.0.0.1", 0)
        self.client = subprocess.Popen(
            [sys.executable, "-m", "tests.foxglove_client", self.view.url, "600"],
            cwd=REPO, stdout=subprocess.PIPE, text=True)
        time.sleep(1.0)  # connected and subscribed before the loop starts

    def attach_to_loop(self, loop) -> None:
        self.view.attach(loop.writer)
        self.t_attach = time.monotonic()

    def close(self) -> None:
        self.view.close()  # the client sees the server go and prints what it received
        wall = time.monotonic() - getattr(self, "t_attach", time.monotonic())
        out, _ = self.client.communicate(timeout=30)
        counts = json.loads(out or "{}")
        TICK_EXTRA["live"] = (self.view.published, counts.get("/tcp_pose", 0))
        TICK_EXTRA.setdefault("live_cpu", []).append(
            (self.view.cpu_time, wall, self.view.published))


@contextlib.contextmanager
def _live_view(on: bool):
    if not on:
        yield None
        return
    bench = _LiveBench()
    try:
        yield bench
    finally:
        bench.close()


TICK_EXTRA: dict[str, object] = {}
#: the estimator of the tick case (--estimator; None: the config file's)
TICK_ESTIMATOR: list[str | None] = [None]

CASES["tick"] = Case(
    "tick",
    lambda calls: (lambda i: None),
    "whole FOLLOW tick of ur_surface.loop incl. log commit, via run_session + BenchDriver",
    timer=time_tick,
)
CASES["live.tick"] = Case(
    "live.tick",
    lambda calls: (lambda i: None),
    "the tick with --live on: live server publishing at 50 Hz, a client subscribed",
    timer=lambda calls: time_tick(calls, live=True),
)


# --- running --------------------------------------------------------------------------------


def time_calls(fn: Call, calls: int) -> np.ndarray:
    """ns per call of ``fn(i)``, each call timed alone (after a short warm-up)."""
    for i in range(min(2000, calls)):
        fn(i)
    out = np.empty(calls, dtype=np.int64)
    clock = time.perf_counter_ns
    for i in range(calls):
        t0 = clock()
        fn(i)
        out[i] = clock() - t0
    return out


def measure(c: Case, calls: int) -> np.ndarray:
    """us per call of case ``c``, with the GC frozen and disabled."""
    fn = None if c.timer is not None else c.setup(calls)
    gc.collect()
    gc.freeze()
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        ns = c.timer(calls) if c.timer is not None else time_calls(fn, calls)
    finally:
        if was_enabled:
            gc.enable()
        gc.unfreeze()
    return ns * 1e-3


def select(only: str | None) -> list[str]:
    if not only:
        return list(CASES)
    names: list[str] = []
    for token in (t.strip() for t in only.split(",")):
        if not token:
            continue
        hits = [n for n in CASES if n == token or n.startswith(token + ".")]
        if not hits:
            raise SystemExit(f"bench: unknown case {token!r} (see --list)")
        names += [n for n in hits if n not in names]
    return names


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="comma-separated case names or group prefixes")
    ap.add_argument("--calls", type=int, default=100_000, help="calls per case (default 1e5)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="measure each case this many times, keep the least disturbed run "
                    "(lowest median); every tick run is printed (default 1)")
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    ap.add_argument("--estimator", choices=list(ESTIMATORS),
                    help="estimator of the tick case (default: config/paper.yaml's)")
    args = ap.parse_args(argv)
    TICK_ESTIMATOR[0] = args.estimator
    if args.list:
        for c in CASES.values():
            print(f"{c.name:34s} {c.doc}")
        return 0
    if args.calls < 100:
        raise SystemExit("bench: --calls must be >= 100")
    if args.repeat < 1:
        raise SystemExit("bench: --repeat must be >= 1")
    names = select(args.only)
    # the baseline and the scipy equivalents of the selected cases are measured as well
    extra = [BASELINE] + [CASES[n].scipy_equivalent for n in names if CASES[n].scipy_equivalent]
    for n in extra:
        if n not in names:
            names.append(n)

    print(f"ur_surface bench: {args.calls} calls per case, python {platform.python_version()}, "
          f"numpy {np.__version__}, scipy {scipy.__version__}, {platform.machine()}; "
          "GC frozen+disabled per case")
    overhead = measure(Case("timer", lambda calls: (lambda i: None), ""), args.calls)
    print(f"timer overhead (empty call, included in every figure): median "
          f"{np.median(overhead):.2f} us, p99 {np.percentile(overhead, 99):.2f} us")
    results: dict[str, tuple[float, ...]] = {}
    tick_runs: list[tuple[float, ...]] = []
    live_runs: list[tuple[float, ...]] = []
    # with both, each tick run is followed by a live.tick run: the pair sees the same machine
    paired = "tick" in names and "live.tick" in names
    for n in names:
        if paired and n == "live.tick":
            continue
        best: tuple[float, ...] | None = None
        for k in range(args.repeat):
            # paired runs alternate their order (tick, live / live, tick, ...): a drift of the
            # machine's speed during a pair does not always favour the same one
            order = ("tick", "live.tick") if k % 2 == 0 else ("live.tick", "tick")
            for case_name in order if paired and n == "tick" else (n,):
                # the baseline just before each run: how fast the machine was at that moment
                baseline = float(np.median(measure(CASES[BASELINE], args.calls)))
                us = measure(CASES[case_name], args.calls)
                run = (float(np.median(us)), float(np.percentile(us, 99)))
                if case_name in ("tick", "live.tick"):
                    run += (len(us), *TICK_EXTRA["compute_us"], baseline)
                    (tick_runs if case_name == "tick" else live_runs).append(run)
                if case_name != n:
                    if results.get(case_name) is None or run[0] < results[case_name][0]:
                        results[case_name] = run
                elif best is None or run[0] < best[0]:
                    best = run
        results[n] = best
    base = results[BASELINE][0]
    print(f"\n{'case':34s} {'median us':>10s} {'p99 us':>9s} {'x scipy':>8s} {'vs scipy eq.':>13s}")
    for n in names:
        med, p99 = results[n][:2]
        eq = CASES[n].scipy_equivalent
        speedup = f"{results[eq][0] / med:10.1f} x" if eq else ""
        print(f"{n:34s} {med:10.2f} {p99:9.2f} {med / base:8.2f} {speedup:>13s}")
    print(f"(x scipy: median / median of {BASELINE}; vs scipy eq.: how many times faster than "
          "the scipy call doing the same)")
    if "tick" in results:
        lim_med, lim_p99 = TICK_TARGET_US
        med, p99, n_ticks = results["tick"][:3]
        print(f"\ntick ({args.estimator or 'rgd, the config'}): {n_ticks} FOLLOW ticks per run; "
              f"log rows {TICK_EXTRA['rows']}, dropped "
              f"{TICK_EXTRA['dropped_rows']}; realtime {TICK_EXTRA['realtime']}")
        print(f"{'run':>4s} {'median us':>10s} {'p99 us':>9s} {'compute med':>12s} "
              f"{'compute p99':>12s} {'baseline us':>12s}  target")
        passed = 0
        for k, (r_med, r_p99, _, r_cmed, r_cp99, r_base) in enumerate(tick_runs, 1):
            ok = r_med <= lim_med and r_p99 <= lim_p99
            passed += ok
            print(f"{k:4d} {r_med:10.2f} {r_p99:9.2f} {r_cmed:12.1f} {r_cp99:12.1f} "
                  f"{r_base:12.2f}  {'PASS' if ok else 'FAIL'}")
        print("(compute: the loop's own compute_us, read -> servo_l; baseline: the median of "
              f"{BASELINE} measured just before the run)")
        ok = med <= lim_med and p99 <= lim_p99
        kept = "" if len(tick_runs) == 1 else (
            f" (the least disturbed of {len(tick_runs)} runs; {passed} of them met it)")
        print(f"TARGET (issue 3) whole tick: median {med:.1f} us <= {lim_med:.0f} us, "
              f"p99 {p99:.1f} us <= {lim_p99:.0f} us{kept}: {'PASS' if ok else 'FAIL'}")
    if live_runs:
        _print_live(tick_runs, live_runs)
    return 0


def _print_live(tick_runs: list[tuple[float, ...]], live_runs: list[tuple[float, ...]]) -> None:
    """The live view's cost on the tick: live.tick against the tick run just before it."""
    published, received = TICK_EXTRA.get("live", (0, 0))
    print(f"\nlive.tick: the tick with --live on (server on 127.0.0.1, 50 Hz publishing, one "
          f"client subscribed; last run: {published} rows published, {received} /tcp_pose "
          "messages received by the client)")
    print(f"{'run':>4s} {'median us':>10s} {'p99 us':>9s} {'compute med':>12s} "
          f"{'off: median':>12s} {'on - off':>9s}")
    deltas = []
    for k, run in enumerate(live_runs):
        off = tick_runs[k][0] if k < len(tick_runs) else math.nan
        deltas.append(run[0] - off)
        print(f"{k + 1:4d} {run[0]:10.2f} {run[1]:9.2f} {run[3]:12.1f} {off:12.2f} "
              f"{deltas[-1]:9.2f}")
    cpu = TICK_EXTRA.get("live_cpu", [])
    if cpu:
        per_s = [c / w * 1e3 for c, w, _ in cpu if w > 0]
        per_row = [c / p * 1e6 for c, _, p in cpu if p > 0]
        print(f"live view thread: {np.median(per_s):.1f} ms of CPU per second of run "
              f"(median of {len(per_s)} runs; {np.median(per_row):.0f} us per published row; "
              "its own thread only, not the SDK's sending threads nor the client)")
    if tick_runs:
        on, off = min(r[0] for r in live_runs), min(r[0] for r in tick_runs)
        d = float(np.median(deltas))
        print(f"TARGET (issue 13) live view cost on the tick median: {d:+.2f} us (median of "
              f"the {len(deltas)} paired differences; best runs on {on:.2f} / off {off:.2f} us)"
              f" < 2 us: {'PASS' if d < 2.0 else 'FAIL'}")


if __name__ == "__main__":
    sys.exit(main())
