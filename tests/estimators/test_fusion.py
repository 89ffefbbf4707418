"""The ``fusion`` estimator, open loop: force direction + velocity constraint (issue 10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.estimators.scenarios import DT, N_TRUE, T1, T2, circle_velocities, rotated
from ur_surface.estimators import ESTIMATORS, Fusion, UpdateStatus, make_estimator
from ur_surface.geometry import sphere_distance

ONE_DEG = math.radians(1.0)
F_N = 10.0  #: [N] the paper's desired force
MU = 0.2  #: friction of the synthetic contact


def contact_forces(normals, velocities, mu=MU, f_n=F_N, noise=0.0, bias=(0.0, 0.0, 0.0),
                   seed=0):
    """(N, 3) forces of the environment on the tool: ``f_n n - mu f_n slip_dir + bias + noise``.

    ``normals`` (3,) or (N, 3) true normals; the slip is ``velocities`` projected into the true
    tangent plane (the surface's own motion along its normal is not slip)."""
    v = np.asarray(velocities, dtype=float)
    n = np.broadcast_to(np.asarray(normals, dtype=float), v.shape)
    slip = v - np.sum(v * n, axis=1)[:, None] * n
    speed = np.linalg.norm(slip, axis=1)[:, None]
    slip_dir = slip / np.maximum(speed, 1e-3)
    rng = np.random.default_rng(seed)
    return f_n * n - mu * f_n * slip_dir + np.asarray(bias) + noise * rng.standard_normal(v.shape)


def run(est, velocities, forces, truth=None):
    """Feed the samples; (N,) errors [rad] to ``truth``, or (N, 3) estimates without it."""
    out = np.empty(len(velocities)) if truth is not None else np.empty((len(velocities), 3))
    for k, (v, f) in enumerate(zip(velocities, forces, strict=True)):
        n = est.update(v, DT, f)
        if truth is None:
            out[k] = n
        else:
            out[k] = sphere_distance(n, truth[k] if np.ndim(truth) == 2 else truth)
    return out


def fusion(n0=None, **params):
    params.setdefault("friction", MU)
    return make_estimator("fusion", rotated(N_TRUE, T1, 10.0) if n0 is None else n0, **params)


# --- interface --------------------------------------------------------------------------------


def test_registered_with_flags():
    assert ESTIMATORS["fusion"] is Fusion
    assert Fusion.uses_force and Fusion.runs_at_standstill
    for name in ("ial", "rgd", "rgd-re", "rgd-n"):
        assert not ESTIMATORS[name].uses_force
        assert not ESTIMATORS[name].runs_at_standstill


@pytest.mark.parametrize("name", ["ial", "rgd", "rgd-re", "rgd-n"])
def test_velocity_estimators_ignore_the_force(name):
    a = make_estimator(name, rotated(N_TRUE, T1, 30.0))
    b = make_estimator(name, rotated(N_TRUE, T1, 30.0))
    vs = circle_velocities(2.0)
    fs = contact_forces(N_TRUE, vs, noise=1.0)
    fs[::7] = math.nan  # not even checked
    for v, f in zip(vs, fs, strict=True):
        a.update(v, DT)
        b.update(v, DT, f)
        assert a.status is b.status
    np.testing.assert_array_equal(a.normal, b.normal)


def test_zero_friction_and_learning_off_are_accepted_but_not_negative():
    est = make_estimator("fusion", N_TRUE, friction=0.0, friction_rate=0.0)
    assert est.params["friction"] == 0.0 and est.friction == 0.0
    with pytest.raises(ValueError, match="friction"):
        make_estimator("fusion", N_TRUE, friction=-0.1)
    with pytest.raises(ValueError, match="gamma"):
        make_estimator("fusion", N_TRUE, gamma=0.0)


# --- standstill -------------------------------------------------------------------------------


def test_standstill_converges_within_one_second_from_ten_degrees():
    est = fusion()
    steps = 1000  # 2 s, no sliding at all
    vs = np.zeros((steps, 3))
    fs = contact_forces(N_TRUE, vs, noise=0.3)  # the sim's F/T noise
    errors = run(est, vs, fs, truth=N_TRUE)
    assert errors[0] > math.radians(9.0)
    assert np.all(errors[499:] < ONE_DEG), math.degrees(errors[499])  # within 1 s
    # what remains is the F/T noise filtered at gamma: (0.3 N / 10 N) sqrt(gamma dt / 2) per
    # tangent axis, 0.24 deg at gamma 20
    assert np.mean(errors[-250:]) < math.radians(0.3)
    assert est.excitation == pytest.approx(F_N, rel=0.1)


def test_a_dip_of_the_normal_force_does_not_throw_the_estimate():
    # a 1 N lateral force error (a payload leak) turns the force direction by 1 N / f_n: 5.7 deg
    # at 10 N, 27 deg in a dip to 2 N (a ringing force loop); the dip is not followed
    steps = 1500
    f_n = np.full(steps, F_N)
    f_n[1000:1150] = 2.0  # 0.3 s
    vs = np.zeros((steps, 3))
    fs = f_n[:, None] * N_TRUE + 1.0 * T1
    errors = run(fusion(n0=N_TRUE), vs, fs, truth=N_TRUE)
    before = errors[999]
    assert before == pytest.approx(math.atan(1.0 / F_N), abs=0.01)
    assert np.max(errors[1000:]) < before + math.radians(0.5)


def test_hold_below_the_minimum_contact_force():
    est = fusion(force_min=1.0)
    before = est.normal.copy()
    rng = np.random.default_rng(3)
    for _ in range(500):  # sensor noise of a tool in the air: < 1 N along the estimate
        est.update(rng.normal(size=3) * 0.01, DT, rng.normal(size=3) * 0.2)
        assert est.status is UpdateStatus.OK
    np.testing.assert_array_equal(est.normal, before)
    assert est.excitation == 0.0


# --- sliding ----------------------------------------------------------------------------------


@pytest.mark.parametrize("mu_known", [MU, 0.8 * MU, 1.2 * MU])
def test_sliding_with_friction_known_to_20_percent(mu_known):
    vs = circle_velocities(6.0, freq=0.05)  # the paper's 16 mm/s
    fs = contact_forces(N_TRUE, vs, noise=0.3)
    errors = run(fusion(friction=mu_known), vs, fs, truth=N_TRUE)
    # along the slip the residual friction is (mu - mu_true) f_n: about atan(0.04) = 2.3 deg,
    # split between force and the (exact, static-plane) velocity constraint
    assert np.mean(errors[-1500:]) < math.radians(1.0 if mu_known == MU else 2.3)


def test_without_friction_compensation_the_slip_biases_the_force_direction():
    vs = circle_velocities(6.0, freq=0.05)
    fs = contact_forces(N_TRUE, vs)
    comp = run(fusion(friction=MU), vs, fs, truth=N_TRUE)
    none = run(fusion(friction=0.0, surface_speed=1.0), vs, fs, truth=N_TRUE)
    assert np.mean(comp[-1500:]) < 0.2 * np.mean(none[-1500:])
    assert np.mean(none[-1500:]) > math.radians(0.5 * math.degrees(math.atan(MU)))


def test_curved_path_plane_is_not_mistaken_for_the_normal():
    # a sphere R 0.3 m, a 50 mm circle on it: velocity-only estimators settle on the normal of
    # the path's plane (asin(r/R) = 9.6 deg off); the force tells the surface normal
    R, r, w = 0.3, 0.05, 2 * math.pi * 0.05
    t = np.arange(1, 15000) * DT
    axis = N_TRUE
    ring = np.sqrt(R * R - r * r) * axis[None, :] + r * (
        np.cos(w * t)[:, None] * T1 + np.sin(w * t)[:, None] * T2)
    normals = ring / R
    vs = r * w * (-np.sin(w * t)[:, None] * T1 + np.cos(w * t)[:, None] * T2)
    fs = contact_forces(normals, vs, noise=0.3)
    est = fusion(n0=normals[0])
    errors = run(est, vs, fs, truth=normals)
    assert np.mean(errors[-5000:]) < math.radians(0.5)
    # the path plane's normal satisfies n^T v = 0 at every instant: a velocity-only estimator
    # that is there stays there, 9.6 deg from the surface
    rgdn = make_estimator("rgd-n", N_TRUE)
    errs_v = [sphere_distance(rgdn.update(v, DT), n) for v, n in zip(vs, normals, strict=True)]
    assert np.min(errs_v) > math.radians(9.0)


def sphere_circle(R, r, freq, duration):
    """(normals, velocities) of a circle of radius ``r`` on a sphere of radius ``R``."""
    w = 2 * math.pi * freq
    t = np.arange(1, int(duration / DT)) * DT
    ring = np.sqrt(R * R - r * r) * N_TRUE[None, :] + r * (
        np.cos(w * t)[:, None] * T1 + np.sin(w * t)[:, None] * T2)
    vs = r * w * (-np.sin(w * t)[:, None] * T1 + np.cos(w * t)[:, None] * T2)
    return ring / R, vs


def test_learned_curvature_removes_the_lag_on_a_fast_path_on_a_sphere():
    # 157 mm/s on R 0.3 m: the normal turns at V / R = 0.52 rad/s; following it by the force
    # alone lags by V / (R gamma) = 1.5 deg at gamma 20; the learned shape operator predicts it
    normals, vs = sphere_circle(0.3, 0.05, 0.5, 20.0)
    fs = contact_forces(normals, vs, noise=0.3)
    plain = run(fusion(n0=normals[0], curvature_gain=0.0), vs, fs, truth=normals)
    est = fusion(n0=normals[0])
    learned = run(est, vs, fs, truth=normals)
    assert np.mean(plain[-2500:]) > math.radians(1.2)
    assert np.mean(learned[-2500:]) < math.radians(0.5)
    # the curvature it learned: about I / R in the tangent plane (1 / 0.3 m = 3.3 1/m)
    w = np.array(est._w)
    W = np.array([[w[0], w[1], w[2]], [w[1], w[3], w[4]], [w[2], w[4], w[5]]])
    for axis in (T1, T2):
        assert axis @ W @ axis == pytest.approx(1.0 / 0.3, rel=0.35)


def test_curvature_learning_off_and_on_a_flat_part_learns_nothing():
    vs = circle_velocities(10.0, freq=0.5)
    fs = contact_forces(N_TRUE, vs, noise=0.3)
    est = fusion(n0=N_TRUE)
    errors = run(est, vs, fs, truth=N_TRUE)
    assert np.max(np.abs(est._w)) < 0.3  # [1/m]: a radius above 3 m
    assert np.mean(errors[-2500:]) < math.radians(0.5)
    with pytest.raises(ValueError, match="curvature_gain"):
        fusion(curvature_gain=-1.0)


def test_turn_rate_state_follows_a_rotating_part_with_less_lag():
    # a static contact point on a part turning at 0.2 rad/s: gamma alone lags by 0.2 / gamma
    t = np.arange(1, 2500) * DT  # 5 s, 1 rad: within the guess's hemisphere
    normals = np.cos(0.2 * t)[:, None] * N_TRUE + np.sin(0.2 * t)[:, None] * T1
    vs = np.zeros((len(t), 3))
    fs = contact_forces(normals, vs)
    plain = run(fusion(n0=normals[0], gamma=10.0), vs, fs, truth=normals)
    rate = run(fusion(n0=normals[0], gamma=10.0, rate_gain=25.0, rate_memory=100.0), vs, fs,
               truth=normals)
    assert np.mean(plain[-500:]) == pytest.approx(0.02, rel=0.1)  # 0.2 / 10 rad
    assert np.mean(rate[-500:]) < 0.1 * np.mean(plain[-500:])


def test_moving_surface_tracked_from_the_force():
    # the paper's plate: the normal turns by +-15 deg at 1/(4 pi) Hz; the contact point moves
    # along the normal too, so the raw velocity is not tangent
    t = np.arange(1, 20000) * DT
    theta = math.pi / 12 * np.sin(2 * math.pi / (4 * math.pi) * t)
    normals = np.cos(theta)[:, None] * N_TRUE + np.sin(theta)[:, None] * T1
    w = 2 * math.pi * 0.05
    vs = 0.05 * w * (-np.sin(w * t)[:, None] * T1 + np.cos(w * t)[:, None] * T2)
    vs += 0.006 * np.sin(0.5 * t)[:, None] * normals  # the surface's normal speed
    fs = contact_forces(normals, vs, noise=0.3)
    est = fusion(n0=normals[0])
    errors = run(est, vs, fs, truth=normals)
    assert np.mean(errors[2500:]) < math.radians(1.0)


def test_biased_force_while_sliding_fast_leans_on_the_velocity():
    vs = circle_velocities(20.0, freq=0.5)  # 157 mm/s on a static plane: velocity is exact
    bias = 1.5 * T1  # a 1.5 N lateral bias: 8.5 deg on the force direction alone
    fs = contact_forces(N_TRUE, vs, bias=bias, noise=0.3)
    est = fusion(n0=N_TRUE, bias_rate=0.0)  # the distrust alone (the bias is not learned)
    errors = run(est, vs, fs, truth=N_TRUE)
    force_only = run(fusion(n0=N_TRUE, surface_speed=10.0, bias_rate=0.0), vs, fs,
                     truth=N_TRUE)
    assert np.mean(force_only[-2500:]) > math.radians(6.0)
    assert np.mean(errors[-2500:]) < math.radians(2.0)
    assert est.disagreement > 0.0
    assert est.force_weight < 0.5


def tangent_bias(est) -> np.ndarray:
    """The learned force bias ``b`` [N] (3,) in the true tangent plane, base axes."""
    b = np.array([est._bx, est._by, est._bz])
    return b - (b @ N_TRUE) * N_TRUE


def test_force_bias_learned_from_the_velocity_while_sliding_fast():
    # the same 1.5 N lateral bias, 90 s: the along-slip disagreement f_n d = b . u sweeps every
    # tangent direction as the slip turns; the learned bias is removed from the force
    vs = circle_velocities(90.0, freq=0.5)
    bias = 1.5 * T1
    fs = contact_forces(N_TRUE, vs, bias=bias, noise=0.3)
    est = fusion(n0=N_TRUE)
    errors = run(est, vs, fs, truth=N_TRUE)
    np.testing.assert_allclose(tangent_bias(est), bias, atol=0.15)
    assert np.mean(errors[-5000:]) < math.radians(0.6)
    est.reset()
    assert (est._bx, est._by, est._bz) == (0.0, 0.0, 0.0)


def test_force_bias_not_learned_at_the_papers_speed_on_a_moving_part():
    # at 16 mm/s the velocity constraint is off by the part's own normal speed (surface_speed
    # 10 mm/s): far too noisy to see a bias of a few tenths of a newton; learning stays off
    vs = circle_velocities(30.0, freq=0.05)
    fs = contact_forces(N_TRUE, vs, bias=0.5 * T1, noise=0.3)
    est = fusion(n0=N_TRUE)
    run(est, vs, fs)
    assert math.hypot(est._bx, est._by, est._bz) < 0.05


def test_force_bias_learned_at_the_papers_speed_on_a_part_that_does_not_move():
    # the same slow circle on a static plane: with bias_speed 0.01 m/s (the user says the part
    # does not move) the along-slip disagreement is the bias alone, and it is learned
    vs = circle_velocities(60.0, freq=0.05)
    bias = 0.5 * T1
    fs = contact_forces(N_TRUE, vs, bias=bias, noise=0.3)
    default = fusion(n0=N_TRUE)
    errors_default = run(default, vs, fs, truth=N_TRUE)
    est = fusion(n0=N_TRUE, bias_speed=0.01)
    errors = run(est, vs, fs, truth=N_TRUE)
    np.testing.assert_allclose(tangent_bias(est), bias, atol=0.15)
    assert math.hypot(default._bx, default._by, default._bz) < 0.1
    assert np.mean(errors[-5000:]) < 0.5 * np.mean(errors_default[-5000:])


def payload_leak(normals, dm):
    """(N, 3) a payload mass error's leak ``dm (g - Q g)`` [N], base axes, ``Q`` the shortest
    rotation from ``normals[0]`` (the sensor zeroed there) to each normal (the tool follows)."""
    from scipy.spatial.transform import Rotation

    g = np.array([0.0, 0.0, -9.81])
    out = np.empty_like(normals)
    for k, n in enumerate(normals):
        axis = np.cross(normals[0], n)
        s = np.linalg.norm(axis)
        rot = Rotation.from_rotvec(axis / s * math.atan2(s, normals[0] @ n)) if s > 1e-12 else (
            Rotation.identity())
        out[k] = dm * (g - rot.apply(g))
    return out


def test_payload_error_learned_on_a_part_that_does_not_move():
    # a static sphere R 0.3 m, the 50 mm circle at 0.05 Hz, a 0.2 kg payload error: its leak
    # changes with the tilt (up to 0.64 N), which a constant bias cannot follow; payload_rate
    # learns the mass error itself
    normals, vs = sphere_circle(0.3, 0.05, 0.05, 60.0)
    fs = contact_forces(normals, vs, noise=0.3) + payload_leak(normals, 0.2)
    bias_only = run(fusion(n0=normals[0], bias_speed=0.01), vs, fs, truth=normals)
    est = fusion(n0=normals[0], bias_speed=0.01, payload_rate=100.0)
    errors = run(est, vs, fs, truth=normals)
    assert 0.1 < est._dm < 0.3  # [kg], 0.15 measured
    assert np.mean(errors[-5000:]) < 0.5 * np.mean(bias_only[-5000:])  # 0.44 vs 1.79 deg
    assert np.mean(errors[-5000:]) < math.radians(0.7)
    est.reset()
    assert est._dm == 0.0


def test_friction_learning_on_a_static_surface():
    vs = circle_velocities(30.0, freq=0.2)
    fs = contact_forces(N_TRUE, vs, noise=0.3)
    est = fusion(friction=0.05, friction_rate=0.5)
    errors = run(est, vs, fs, truth=N_TRUE)
    assert est.friction == pytest.approx(MU, abs=0.02)
    assert np.mean(errors[-2500:]) < math.radians(1.0)
    est.reset()
    assert est.friction == 0.05  # back to the configured coefficient


# --- bad input --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("force", "status"),
    [
        (np.array([math.nan, 0.0, 10.0]), UpdateStatus.NON_FINITE_FORCE),
        (np.array([0.0, math.inf, 10.0]), UpdateStatus.NON_FINITE_FORCE),
        (np.array([0.0, 0.0, 1e5]), UpdateStatus.FORCE_OUT_OF_RANGE),
        (np.array([1e200, 1e200, 0.0]), UpdateStatus.NON_FINITE_FORCE),
        ([0.0, math.nan, 10.0], UpdateStatus.NON_FINITE_FORCE),
        (None, UpdateStatus.BAD_FORCE_SHAPE),
        (np.zeros(2), UpdateStatus.BAD_FORCE_SHAPE),
        (np.zeros(6), UpdateStatus.BAD_FORCE_SHAPE),
        ("up", UpdateStatus.BAD_FORCE_SHAPE),
        (np.array([1j, 0, 10]), UpdateStatus.BAD_FORCE_SHAPE),
    ],
)
def test_bad_force_is_refused_and_changes_nothing(force, status):
    vs = circle_velocities(1.0)
    fs = contact_forces(N_TRUE, vs, noise=0.3)
    est, twin = fusion(friction_rate=0.5), fusion(friction_rate=0.5)
    run(est, vs[:300], fs[:300])
    run(twin, vs[:300], fs[:300])
    before, mu, d = est.normal.copy(), est.friction, est.disagreement
    out = est.update(vs[300], DT, force)
    assert est.status is status and est.status.refused
    np.testing.assert_array_equal(out, before)
    assert (est.friction, est.disagreement) == (mu, d)
    np.testing.assert_array_equal(run(est, vs[301:], fs[301:]), run(twin, vs[301:], fs[301:]))


def test_bad_velocity_with_good_force_is_refused():
    est = fusion()
    before = est.normal.copy()
    est.update(np.array([math.nan, 0.0, 0.0]), DT, F_N * N_TRUE)
    assert est.status is UpdateStatus.NON_FINITE
    np.testing.assert_array_equal(est.normal, before)


def test_unit_norm_and_hemisphere_under_random_input():
    rng = np.random.default_rng(11)
    est = fusion(n0=N_TRUE, gamma=200.0)
    for _ in range(5000):
        f = rng.normal(size=3) * 10.0 ** rng.uniform(-1, 2.5)
        n = est.update(rng.normal(size=3) * 10.0 ** rng.uniform(-4, 0.5), DT, f)
        assert abs(math.sqrt(n @ n) - 1.0) < 1e-12
        assert n @ N_TRUE >= 0.0


def test_fixed_part_sets_the_static_part_learning_and_an_explicit_value_wins():
    est = fusion(fixed_part=True)
    assert est.params["bias_speed"] == 0.01 and est.params["payload_rate"] == 100.0
    assert fusion(fixed_part=True, bias_speed=0.05).params["bias_speed"] == 0.05
    default = fusion(bias_speed=None, payload_rate=None)  # the config's null: the defaults
    assert default.params["bias_speed"] == 0.2 and default.params["payload_rate"] == 0.0
    assert fusion(fixed_part=False).params == default.params
    with pytest.raises(ValueError, match="fixed_part"):
        fusion(fixed_part=-1.0)


def test_contact_give_is_not_learned_as_a_force_bias_on_a_fixed_part():
    # a static plane, the 50 mm circle at 0.5 Hz; the normal force rings with the path
    # (10 +- 4 N) and the tool sinks into the compliant contact as it rises, n . v = -kappa
    # df_n/dt (0.2 mm/N: 5 kN/m): periodic with the slip direction, it reads as a force bias
    # along the slip unless the compliance is learned; no force bias in the data
    w, kappa = 2.0 * math.pi * 0.5, 2.0e-4
    vs = circle_velocities(40.0, freq=0.5)
    t = np.arange(1, len(vs) + 1) * DT
    f_n = 10.0 + 4.0 * np.sin(w * t + 0.7)
    vs = vs - kappa * (4.0 * w * np.cos(w * t + 0.7))[:, None] * N_TRUE
    fs = contact_forces(N_TRUE, vs, f_n=f_n[:, None], noise=0.3)
    moving = fusion(n0=N_TRUE, bias_speed=0.01, payload_rate=100.0)
    fixed = fusion(n0=N_TRUE, fixed_part=True)
    errors_moving = run(moving, vs, fs, truth=N_TRUE)
    errors_fixed = run(fixed, vs, fs, truth=N_TRUE)

    # measured: kappa 0.77 of the truth (the F/T noise in the force's rate), the spurious
    # bias 0.05 N instead of 0.16 N, the error over the last 10 s 0.44 deg instead of 1.01 deg
    assert fixed._kappa > 0.5 * kappa
    assert np.linalg.norm(tangent_bias(fixed)) < 0.5 * np.linalg.norm(tangent_bias(moving))
    assert np.mean(errors_fixed[-5000:]) < 0.6 * np.mean(errors_moving[-5000:])
