"""Plain NumPy twins of the unrolled hot paths, and hypothesis properties that both agree.

The tick's code works on Python floats with squared norms, unpacked tuples and scalar-first
quaternions, because that is several times faster than NumPy on (3,)/(6,) arrays
(``tools/bench.py``). Each twin here says the same thing the obvious way:

- :class:`ur_surface.safety.SampleGuard`'s finiteness and spike checks;
- Algorithm 1 in quaternion form (:func:`ur_surface.geometry.align_z_quat_wxyz`) against its
  matrix form (:func:`~ur_surface.geometry.align_z_to_vector`);
- the admittance's float step (:meth:`ur_surface.admittance.Admittance.step_aligned`) against
  the matrix step (:meth:`~ur_surface.admittance.Admittance.step` with Algorithm 2's matrices),
  and its constants prepared once per (``dt``, gains) against constants computed afresh;
- the loop's log packing (:meth:`ur_surface.loop.steps.TickSteps._log`) against a row packed
  by column name;
- the feed-forward's float reference (:func:`ur_surface.feedforward.lead_point`,
  :func:`~ur_surface.feedforward.tangent_plane_shift`, the lead between the ramps of
  :meth:`~ur_surface.feedforward.PathFeedForward.reference`) against NumPy and
  :func:`~ur_surface.feedforward.lead_scale`;
- the circle path on floats, with its phase shared by ``sample`` and ``sample_rates``, against
  the NumPy formula and a fresh path;
- the tick's float forms (the paths' ``sample_floats`` / ``rates_floats``, the feed-forward's
  ``reference_floats``, Algorithm 1 on a rotation's rows) against the array forms, bit for bit,
  on the circle and on a CSV path that turns.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from ur_surface.admittance import Admittance, AdmittanceStatus
from ur_surface.config import load_config
from ur_surface.drivers.base import RobotState
from ur_surface.faults import FaultCode
from ur_surface.geometry import (
    ALIGN_DEGENERATE_SIN,
    align_gain_matrix,
    align_z_quat_wxyz,
    align_z_to_vector,
    matrix_from_quat_wxyz,
)
from ur_surface.loop import run_session
from ur_surface.phases import Phase
from ur_surface.safety import LimitsConfig, SampleGuard
from ur_surface.safety.guards import _nonfinite
from ur_surface_sim.mock_driver import MockDriver
from ur_surface_sim.world import World

LIM = LimitsConfig()
finite = st.floats(-50.0, 50.0, allow_nan=False)
vec6 = st.lists(finite, min_size=6, max_size=6)
small6 = st.lists(st.floats(-0.2, 0.2, allow_nan=False), min_size=6, max_size=6)
maybe_bad = st.one_of(finite, st.sampled_from([math.nan, math.inf, -math.inf]))


# --- SampleGuard: finiteness ------------------------------------------------------------------


def nonfinite_twin(f, v, p, q, qd, ts) -> FaultCode:
    """The first of force, speed, pose, joints, timestamp that is not all finite."""
    for code, parts in ((FaultCode.NONFINITE_FORCE, (f,)), (FaultCode.NONFINITE_SPEED, (v,)),
                        (FaultCode.NONFINITE_POSE, (p,)),
                        (FaultCode.NONFINITE_JOINTS, (q, qd)),
                        (FaultCode.NONFINITE_TIMESTAMP, ([ts],))):
        if not all(np.isfinite(np.asarray(x, dtype=float)).all() for x in parts):
            return code
    return FaultCode.NONE


@given(st.lists(st.lists(maybe_bad, min_size=6, max_size=6), min_size=5, max_size=5), maybe_bad)
def test_nonfinite_agrees_with_its_twin(vectors, ts):
    assert _nonfinite(*vectors, ts) == nonfinite_twin(*vectors, ts)


# --- SampleGuard: spikes ----------------------------------------------------------------------


def spike_twin(f, v, p, f0, v0, p0, lim: LimitsConfig) -> tuple[FaultCode, list[float]]:
    """Spike code, and how far each criterion is from its threshold (for the tie filter)."""
    f, v, p, f0, v0, p0 = (np.asarray(x, dtype=float) for x in (f, v, p, f0, v0, p0))
    norm = np.linalg.norm
    rot = (Rotation.from_rotvec(p[3:]) * Rotation.from_rotvec(p0[3:]).inv()).magnitude()
    checks = [
        (norm(f[:3]), lim.force_hard), (norm(f[:3] - f0[:3]), lim.spike_force),
        (norm(f[3:] - f0[3:]), lim.spike_torque), (norm(v[:3] - v0[:3]), lim.spike_speed),
        (norm(v[3:] - v0[3:]), lim.spike_angular_speed), (norm(p[:3] - p0[:3]), lim.spike_position),
        (rot, lim.spike_rotation),
    ]
    margins = [abs(x - thr) / thr for x, thr in checks]
    (fn, hard), (df, sf), (dm, st_), (dv, sv), (dw, sw), (dp, sp), (dr, sr) = checks
    if fn <= hard and (df > sf or dm > st_):
        return FaultCode.SPIKE_FORCE, margins
    if dv > sv or dw > sw:
        return FaultCode.SPIKE_SPEED, margins
    if dp > sp or not dr <= sr:
        return FaultCode.SPIKE_POSE, margins
    return FaultCode.NONE, margins


def _guard_at(f0, v0, p0) -> SampleGuard:
    guard = SampleGuard(LIM)
    s = RobotState()
    s.tcp_force_base[:], s.tcp_speed_base[:], s.tcp_pose_base[:] = f0, v0, p0
    s.timestamp = 1.0
    assert guard.reset(s) == FaultCode.NONE
    return guard


@settings(max_examples=300, suppress_health_check=[HealthCheck.filter_too_much])
@given(vec6, small6, vec6, vec6, small6, small6, st.floats(0.0, 3.0))
def test_spike_check_agrees_with_its_twin(f0, v0, p0, df, dv, dp, scale):
    p0 = [*np.clip(p0[:3], -1, 1), *np.clip(p0[3:], -2, 2)]
    f = [a + scale * b for a, b in zip(f0, df, strict=True)]
    v = [a + 2.0 * scale * b for a, b in zip(v0, dv, strict=True)]
    p = [a + 0.2 * scale * b for a, b in zip(p0, dp, strict=True)]
    expected, margins = spike_twin(f, v, p, f0, v0, p0, LIM)
    assume(min(margins) > 1e-6)  # not on a threshold (squared vs plain norms round apart)
    assert _guard_at(f0, v0, p0)._spike(f, v, p) == expected


# --- Algorithm 1: quaternion form against matrix form -----------------------------------------

unit = st.lists(st.floats(-1, 1, allow_nan=False), min_size=3, max_size=3).filter(
    lambda z: np.linalg.norm(z) > 1e-3)
rotvecs = st.lists(st.floats(-3, 3, allow_nan=False), min_size=3, max_size=3)


@given(unit, rotvecs)
def test_algorithm_1_quaternion_form_equals_matrix_form(z, rv):
    R_ref = Rotation.from_rotvec(rv).as_matrix()
    zn = np.asarray(z) / np.linalg.norm(z)
    sin_y = np.linalg.norm(np.cross(R_ref[:, 1], zn))
    assume(abs(sin_y - ALIGN_DEGENERATE_SIN) > 1e-9)  # the same branch in both
    R = align_z_to_vector(np.asarray(z), R_ref)
    q = align_z_quat_wxyz(*z, R_ref)
    assert q[0] >= 0.0 and math.isclose(sum(c * c for c in q), 1.0, rel_tol=1e-12)
    np.testing.assert_allclose(matrix_from_quat_wxyz(q), R, atol=1e-9)


# --- the admittance: float step against matrix step -------------------------------------------

gains = st.tuples(st.floats(0.1, 3.0), st.floats(0.1, 3.0), st.floats(1.0, 500.0),
                  st.floats(1.0, 500.0), st.floats(0.0, 300.0), st.floats(0.0, 300.0))


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(vec6, unit, gains, gains, st.floats(0.001, 0.008)),
                min_size=1, max_size=20), rotvecs)
def test_float_step_equals_matrix_step(steps, rv):
    full, fast = Admittance(), Admittance()
    R0 = Rotation.from_rotvec(rv).as_matrix()
    for a in (full, fast):
        a.reset(x_e=[0.01, 0.0, -0.02], R_e=R0)
    for w, n, gp, go, h in steps:
        w, n = np.asarray(w) * [1, 1, 1, 0.1, 0.1, 0.1], np.asarray(n)
        mats = [align_gain_matrix(n, g[i], g[i + 1]) for g in (gp, go) for i in (0, 2, 4)]
        assert full.step(w, *mats, h) is AdmittanceStatus.OK
        assert fast.step_aligned(w, n, gp, go, h) is AdmittanceStatus.OK
        for x, y in zip((fast.x_e, fast.xd_e, fast.q_e, fast.omega_e, fast.R_e),
                        (full.x_e, full.xd_e, full.q_e, full.omega_e, full.R_e), strict=True):
            np.testing.assert_allclose(x, y, rtol=1e-8, atol=1e-10)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(vec6, unit, st.sampled_from([0.002, 0.0019999999999988916, 0.004])),
                min_size=2, max_size=30), gains, gains)
def test_the_prepared_step_constants_are_the_fresh_ones(steps, gp, go):
    # the same gain tuples every tick and a dt that comes back (the loop's case): the memoised
    # constants give bit for bit what constants computed afresh each step (new tuples) give
    kept, fresh = Admittance(), Admittance()
    for w, n, h in steps:
        w = np.asarray(w) * [1, 1, 1, 0.1, 0.1, 0.1]
        assert kept.step_aligned(w, np.asarray(n), gp, go, h) is AdmittanceStatus.OK
        assert fresh.step_aligned(w, np.asarray(n), tuple(list(gp)), tuple(list(go)),
                                  h) is AdmittanceStatus.OK
        for x, y in zip((kept.x_e, kept.xd_e, kept.q_e, kept.omega_e),
                        (fresh.x_e, fresh.xd_e, fresh.q_e, fresh.omega_e), strict=True):
            assert x.tolist() == y.tolist()


# --- the loop's log packing: the staging row against a row packed by column name ---------------

PAPER = Path(__file__).resolve().parents[1] / "config" / "paper.yaml"


def packed_by_name(loop) -> dict[str, float | np.ndarray]:
    """What the tick's row must hold, read from the loop's objects by column name."""
    ctrl, phase = loop.controller, loop.phase
    resting = phase == Phase.ZERO_FT  # the rest before the zero: nothing sent, nothing estimated
    out: dict[str, float | np.ndarray] = {
        "t": loop.state.timestamp, "phase": float(phase),
        "controller_status": float(ctrl.status), "estimator_status": float(ctrl.estimator.status),
        "backoff": float(loop.backoff.active), "dt": loop.dt, "fault": 0.0,
        "tcp_pose_base": loop.state.tcp_pose_base.copy(),
        "command_pose_base": np.full(6, np.nan) if resting else loop.limiter.last_command.copy(),
    }
    if phase > Phase.APPROACH:
        out["normal_est"] = np.array(ctrl.normal, dtype=float)
        out["excitation"] = ctrl.estimator.excitation
        if phase != Phase.RETRACT:
            out["desired_pose_base"] = np.array(ctrl.desired_pose_base, dtype=float)
    else:
        out["normal_est"] = np.full(3, np.nan)
        out["desired_pose_base"] = np.full(6, np.nan)
    return out


@settings(max_examples=3, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.sampled_from(["ial", "rgd", "rgd-re"]), st.integers(0, 9))
def test_log_row_is_packed_by_name(tmp_path, estimator, seed):
    config = load_config(PAPER, ["task.follow_duration=0.2", "task.settle_duration=0.1",
                                 f"sim.seed={seed}"], estimator=estimator)
    driver = MockDriver(World(config.sim), "follower", config.robot.servo_settings())
    checked = []

    def on_tick(loop) -> None:
        w = loop.writer
        for name, value in packed_by_name(loop).items():
            logged = w.row[w.where(name)] if np.ndim(value) else w.row[w.index(name)]
            np.testing.assert_array_equal(logged, value, err_msg=name)
        checked.append(loop.phase)

    with driver:
        result = run_session(config, driver, log_dir=tmp_path, log_name=f"{estimator}{seed}",
                             on_tick=on_tick, handle_signals=False)
    assert {Phase.ZERO_FT, Phase.APPROACH, Phase.FOLLOW} <= set(checked), result.message


# --- feed-forward: the float reference against NumPy ----------------------------------------

unit3 = st.lists(st.floats(-1.0, 1.0, allow_nan=False), min_size=3, max_size=3).map(
    np.array).filter(lambda v: np.linalg.norm(v) > 0.1).map(lambda v: v / np.linalg.norm(v))
vec3 = st.lists(st.floats(-2.0, 2.0, allow_nan=False), min_size=3, max_size=3).map(np.array)


@settings(deadline=None)
@given(vec3, vec3, vec3, st.floats(0.0, 0.3), unit3, vec3)
def test_lead_point_equals_its_numpy_twin(p, v, a, lead, m, shift):
    from ur_surface.feedforward import lead_point, lead_position

    twin = p + (np.eye(3) - np.outer(m, m)) @ (lead * v + lead * lead / 4 * a) + shift
    got = lead_point(p.tolist(), v.tolist(), a.tolist(), lead, m.tolist(), tuple(shift))
    np.testing.assert_allclose(got, twin, rtol=1e-12, atol=1e-14)
    out = np.zeros(3)
    assert lead_position(p, v, a, lead, m, out, tuple(shift)) is out
    assert tuple(out.tolist()) == got  # the array form is the float form


@settings(deadline=None)
@given(vec3, unit3, unit3)
def test_tangent_plane_shift_equals_its_numpy_twin(x_e, n, m):
    from ur_surface.feedforward import tangent_plane_shift

    mn = m @ n
    twin = (np.zeros(3) if abs(mn) < 0.5
            else (np.eye(3) - np.outer(n, n)) @ ((x_e @ n) / mn * m))
    got = tangent_plane_shift(tuple(x_e), tuple(n), m)
    np.testing.assert_allclose(got, twin, rtol=1e-12, atol=1e-14)
    assert tangent_plane_shift(tuple(x_e), tuple(n), tuple(m)) == got  # floats or array


@settings(deadline=None)
@given(st.floats(0.0, 1.0), st.sampled_from([0.0, 0.5, 1e-3]),
       st.sampled_from([10.0, 60.0, math.inf]))
def test_the_lead_between_the_ramps_is_lead_scale_times_the_lead(u, ramp, t_end):
    from ur_surface.config import CircleParams, Config
    from ur_surface.controller import AdaptiveAdmittanceController
    from ur_surface.feedforward import PathFeedForward, lead_position, lead_scale
    from ur_surface.paths import CirclePath

    span = 20.0 if math.isinf(t_end) else t_end
    # times at, just before and just after the ramps' ends, and anywhere in between
    t = float(np.clip(np.random.default_rng(int(u * 1e6)).choice(
        [ramp, math.nextafter(ramp, 0.0), math.nextafter(ramp, 1e9), span - ramp,
         math.nextafter(span - ramp, 0.0), span, u * span]), 0.0, None))
    path = CirclePath(CircleParams(radius=0.05, frequency=0.5, ramp_time=0.0))
    path.reset(np.array([0.4, 0.0, 0.2, math.pi, 0.0, 0.0]))
    cfg = Config()
    ctrl = AdaptiveAdmittanceController(cfg.controller, cfg.estimator)
    ctrl.reset(np.array([0.4, 0.0, 0.2, math.pi, 0.0, 0.0]))
    ff = PathFeedForward(0.1067, ramp, False, t_end)
    p, R = np.zeros(3), np.zeros((3, 3))
    path.sample(t, p, R)
    _, p_ref = ff.reference(path, ctrl, t, p, R)
    v, a, w, wd = np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)
    path.sample_rates(t, v, a, w, wd)
    twin = lead_position(p, v, a, 0.1067 * lead_scale(t, t_end, ramp), path.plane_normal_base,
                         np.zeros(3))
    assert p_ref.tolist() == twin.tolist()


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1.0, 40.0, allow_nan=False), min_size=1, max_size=20),
       st.sampled_from([0.0, 2.0]), st.sampled_from([1, -1]))
def test_the_circle_on_floats_equals_numpy_and_a_fresh_path(times, ramp, direction):
    from ur_surface.config import CircleParams
    from ur_surface.paths import CirclePath, _smooth_phase

    params = CircleParams(radius=0.05, frequency=0.5, ramp_time=ramp, direction=direction)
    start = np.array([0.45, -0.1, 0.22, *Rotation.from_euler("xyz", [2.9, 0.3, -0.7]).as_rotvec()])
    path = CirclePath(params)
    path.reset(start)
    R0 = Rotation.from_rotvec(start[3:]).as_matrix()
    for t in times:
        p, R = np.zeros(3), np.zeros((3, 3))
        path.sample(t, p, R)
        th = _smooth_phase(t, 2.0 * math.pi * 0.5, ramp)
        twin = (start[:3] + 0.05 * (math.cos(th) - 1.0) * R0[:, 0]
                + 0.05 * float(direction) * math.sin(th) * R0[:, 1])
        assert p.tolist() == twin.tolist()
        np.testing.assert_array_equal(R, R0)
        rates = [np.zeros(3) for _ in range(4)]
        path.sample_rates(t, *rates)  # after sample at the same t: its phase reused
        fresh = CirclePath(params)
        fresh.reset(start)
        again = [np.zeros(3) for _ in range(4)]
        fresh.sample_rates(t, *again)  # computed afresh
        for x, y in zip(rates, again, strict=True):
            assert x.tolist() == y.tolist()


# --- the tick's float forms of the path and the feed-forward against their array forms --------


def _turning_csv(tmp_path: Path) -> Path:
    """A 4 s CSV path in the start tool frame that moves and turns (rz = 0.4 t)."""
    t = np.arange(0.0, 4.0, 0.01)
    rows = [(ti, 0.03 * math.sin(ti), 0.02 * (1 - math.cos(ti)), 0.0, 0.0, 0.0, 0.4 * ti)
            for ti in t]
    file = tmp_path / "turning.csv"
    file.write_text("t,x,y,z,rx,ry,rz\n"
                    + "\n".join(",".join(f"{v:.10f}" for v in r) for r in rows))
    return file


def _paths(tmp_path: Path):
    from ur_surface.config import CircleParams, CsvPathParams
    from ur_surface.paths import CirclePath, CsvPath

    start = np.array([0.45, -0.1, 0.22,
                      *Rotation.from_euler("xyz", [2.9, 0.3, -0.7]).as_rotvec()])
    circle = CirclePath(CircleParams(radius=0.05, frequency=0.5, ramp_time=2.0))
    csv = CsvPath(CsvPathParams(file=str(_turning_csv(tmp_path))), period=0.002)
    for path in (circle, csv):
        path.reset(start)
        assert path.plane_normal_xyz == tuple(path.plane_normal_base.tolist())
    return start, (circle, csv)


#: path times: before the start, on and between grid points, in the ramps, after a CSV's end
TIMES = [-0.5, 0.0, 0.001, 0.002, 0.0031, 1.0, 1.2345, 2.0, 3.999, 4.0, 4.5, 7.3]


def test_the_paths_float_forms_are_their_array_forms(tmp_path):
    _, paths = _paths(tmp_path)
    for path in paths:
        for t in TIMES:
            p, R = np.zeros(3), np.zeros((3, 3))
            path.sample(t, p, R)
            p_f, R_f = path.sample_floats(t)
            assert p_f == tuple(p.tolist()), (type(path).__name__, t)
            assert R_f == tuple(tuple(row) for row in R.tolist()), (type(path).__name__, t)
            rates = [np.zeros(3) for _ in range(4)]
            path.sample_rates(t, *rates)
            assert path.rates_floats(t) == tuple(tuple(r.tolist()) for r in rates), t


def test_the_feedforward_float_reference_is_the_array_reference(tmp_path):
    from ur_surface.config import Config
    from ur_surface.controller import AdaptiveAdmittanceController
    from ur_surface.feedforward import PathFeedForward

    start, paths = _paths(tmp_path)
    cfg = Config()
    ctrl = AdaptiveAdmittanceController(cfg.controller, cfg.estimator)
    # x_e = (1, -2, 3) mm: the tangent-plane shift is not zero
    ctrl.reset(start, position_d_base=start[:3] - np.array([0.001, -0.002, 0.003]))
    for path in paths:
        for tangent in (False, True):
            ff = PathFeedForward(0.1067, 0.5, tangent, 3.5)
            for t in TIMES:
                p, R = np.zeros(3), np.zeros((3, 3))
                path.sample(t, p, R)
                R_ref, p_ref = ff.reference(path, ctrl, t, p, R)
                R_ref, p_ref = R_ref.tolist(), p_ref.tolist()  # buffers: reused by the next
                p_f, R_f = path.sample_floats(t)
                R_ref_f, p_ref_f = ff.reference_floats(path, ctrl, t, p_f, R_f)
                assert p_ref_f == tuple(p_ref), (type(path).__name__, tangent, t)
                rows = R_ref_f.tolist() if isinstance(R_ref_f, np.ndarray) else R_ref_f
                assert [list(r) for r in rows] == R_ref, (type(path).__name__, t)
                # and the controller's step takes either form to the same numbers
                ctrl.align(R_ref_f)
                q_floats = ctrl.q_d_wxyz
                ctrl.align(np.array(R_ref))
                assert ctrl.q_d_wxyz == q_floats
