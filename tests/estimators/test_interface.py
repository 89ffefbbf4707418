"""Contract tests written once, run on every registered estimator (issue 2's behaviour list)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.estimators.scenarios import (
    DT,
    N_TRUE,
    T1,
    T2,
    circle_velocities,
    rotated,
    run,
    time_to_reach,
)
from ur_surface.estimators import ESTIMATORS, Estimator, UpdateStatus, make_estimator
from ur_surface.geometry import sphere_distance

#: the velocity-only estimators (the contract with a force: tests/estimators/test_fusion.py)
NAMES = [name for name, cls in ESTIMATORS.items() if not cls.uses_force]
ONE_DEG = math.radians(1.0)

#: static-plane circle (0.05 m, 0.5 Hz), 30 deg off, Table I gains: simulated duration [s] that
#: is long enough for each estimator to settle below 1 deg (IAL's rate is ~0.015/s).
CONVERGENCE_DURATION = {"ial": 300.0, "rgd": 10.0, "rgd-re": 10.0, "rgd-n": 10.0}

#: upper bounds [s] on the time to reach (and stay below) 1 deg in that scenario: about 1.3x
#: what ``tools/converge.py`` prints (ial 234 s, rgd 1.7 s, rgd-re 2.1 s, rgd-n 2.4 s; IAL's
#: ``ln 30 / 0.015 s^-1`` = 227 s predicted), so an estimator that gets slower fails
MAX_TIME_TO_1DEG = {"ial": 300.0, "rgd": 2.3, "rgd-re": 2.8, "rgd-n": 3.2}

#: gains fast enough for the hemisphere test to run in seconds (the law is the same)
FAST = {"ial": {"gamma": 200.0}}


@pytest.fixture(params=NAMES)
def name(request):
    return request.param


def fresh(name, n0=None, **params):
    return make_estimator(name, initial_normal=rotated(N_TRUE, T1, 30.0) if n0 is None else n0,
                          **params)


# --- registry and construction --------------------------------------------------------------


def test_registry_has_the_papers_estimators_with_table_i_defaults():
    assert {"ial", "rgd", "rgd-re"} <= set(ESTIMATORS)
    assert ESTIMATORS["ial"].DEFAULTS == {"gamma": 1.0, "beta": 0.8}
    assert ESTIMATORS["rgd"].DEFAULTS == {"gamma": 250.0}
    assert ESTIMATORS["rgd-re"].DEFAULTS == {"gamma": 1.0e6, "a": 5.0}
    for key, cls in ESTIMATORS.items():
        assert cls.name == key
        assert issubclass(cls, Estimator)


def test_make_estimator_uses_defaults_and_overrides(name):
    est = make_estimator(name, initial_normal=[0.0, 0.0, 2.0])
    assert est.params == dict(ESTIMATORS[name].DEFAULTS)
    key = next(iter(ESTIMATORS[name].DEFAULTS))
    est = make_estimator(name, initial_normal=[0.0, 0.0, 1.0], **{key: 3.5})
    assert est.params[key] == 3.5
    np.testing.assert_array_equal(est.normal, [0.0, 0.0, 1.0])
    assert est.status is UpdateStatus.INITIAL


def test_make_estimator_rejects_unknown_name():
    with pytest.raises(ValueError, match=r"unknown estimator 'rgdx' \(expected one of: ial"):
        make_estimator("rgdx", initial_normal=[0.0, 0.0, 1.0])


@pytest.mark.parametrize(
    ("value", "match"),
    [(-1.0, "must be finite and > 0"), (0.0, "must be finite and > 0"),
     (math.nan, "must be finite and > 0"),
     (math.inf, "must be finite and > 0"), ("1", "must be a number"),
     (True, "must be a number")],
)
def test_make_estimator_rejects_bad_parameter_values(name, value, match):
    key = next(iter(ESTIMATORS[name].DEFAULTS))
    with pytest.raises(ValueError, match=f"parameter {key} {match}"):
        make_estimator(name, initial_normal=[0.0, 0.0, 1.0], **{key: value})


def test_make_estimator_rejects_unknown_parameter(name):
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) gama \(expected: "):
        make_estimator(name, initial_normal=[0.0, 0.0, 1.0], gama=1.0)


@pytest.mark.parametrize("n0", [[0.0, 0.0, 0.0], [0.0, math.nan, 1.0], [1.0, 0.0], "up"])
def test_make_estimator_rejects_bad_initial_normal(name, n0):
    with pytest.raises(ValueError, match="initial_normal must be"):
        make_estimator(name, initial_normal=n0)


# --- the update contract --------------------------------------------------------------------


def test_update_returns_read_only_view_of_the_estimate(name):
    est = fresh(name)
    out = est.update(circle_velocities(0.01)[0], DT)
    assert out is est.normal
    assert not out.flags.writeable
    before = out.copy()
    est.update(circle_velocities(0.01)[1] * 10.0, DT)
    assert not np.array_equal(out, before)  # changed in place: callers copy to keep a value
    assert est.status is UpdateStatus.OK

@pytest.mark.parametrize("any_name", sorted(ESTIMATORS))
def test_the_float_estimate_is_the_array_estimate(any_name):
    # normal_xyz (the tick's floats) and normal (the array) hold the same numbers after
    # construction, every update (used or refused) and a reset; fusion gets a contact force
    rng = np.random.default_rng(3)
    est = make_estimator(any_name, initial_normal=rotated(N_TRUE, T1, 30.0))
    assert est.normal_xyz == tuple(est.normal.tolist())
    for k in range(200):
        velocity = rng.normal(size=3) * 0.05 if k % 50 else np.array([np.nan, 0.0, 0.0])
        est.update(velocity, DT, 10.0 * N_TRUE + rng.normal(size=3))
        assert est.status is (UpdateStatus.OK if k % 50 else UpdateStatus.NON_FINITE), k
        assert est.normal_xyz == tuple(est.normal.tolist()), k
    est.reset(np.array([0.0, 1.0, 1.0]))
    assert est.normal_xyz == tuple(est.normal.tolist())



def test_estimate_has_unit_norm_after_every_update(name):
    rng = np.random.default_rng(7)
    est = fresh(name)
    for k in range(3000):
        scale = 10.0 ** rng.uniform(-4, 1.5)  # 0.1 mm/s .. 30 m/s
        n = est.update(rng.normal(size=3) * scale, DT * rng.uniform(0.5, 2.0))
        assert abs(math.sqrt(n @ n) - 1.0) < 1e-12, k


def test_zero_velocity_from_fresh_state_leaves_the_estimate(name):
    n0 = rotated(N_TRUE, T1, 30.0)
    est = fresh(name, n0=n0)
    start = est.normal.copy()
    for _ in range(1000):
        est.update(np.zeros(3), DT)
    np.testing.assert_array_equal(est.normal, start)
    assert est.status is UpdateStatus.OK
    assert est.excitation == 0.0


def test_static_plane_circle_converges_below_one_degree(name):
    est = fresh(name)  # 30 deg off, Table I gains
    errors = run(est, circle_velocities(CONVERGENCE_DURATION[name]), truth=N_TRUE)
    assert errors[0] == pytest.approx(math.radians(30.0), abs=math.radians(0.5))
    t_1deg = time_to_reach(errors, ONE_DEG)
    assert t_1deg is not None, f"{name}: final error {math.degrees(errors[-1]):.2f} deg"
    assert t_1deg <= MAX_TIME_TO_1DEG[name], f"{name}: {t_1deg:.3f} s to 1 deg"
    assert errors[-1] < 0.5 * ONE_DEG


@pytest.mark.parametrize(
    ("velocity", "status"),
    [
        (np.array([math.nan, 0.0, 0.0]), UpdateStatus.NON_FINITE),
        (np.array([0.0, math.inf, 0.0]), UpdateStatus.NON_FINITE),
        (np.array([0.0, 0.0, -math.inf]), UpdateStatus.NON_FINITE),
        (np.array([math.inf, -math.inf, 0.0]), UpdateStatus.NON_FINITE),
        (np.array([1e3, 0.0, 0.0]), UpdateStatus.OUT_OF_RANGE),
        (np.array([1e200, 1e200, 0.0]), UpdateStatus.NON_FINITE),  # overflows to inf
        (np.zeros(2), UpdateStatus.BAD_SHAPE),
        (np.zeros((3, 1)), UpdateStatus.BAD_SHAPE),
        (np.zeros(4), UpdateStatus.BAD_SHAPE),
        (0.1, UpdateStatus.BAD_SHAPE),
        (None, UpdateStatus.BAD_SHAPE),
        (["a", "b", "c"], UpdateStatus.BAD_SHAPE),
        (np.array([1j, 0, 0]), UpdateStatus.BAD_SHAPE),
        ([0.1, math.nan, 0.0], UpdateStatus.NON_FINITE),  # array-like takes the slow path
    ],
)
def test_bad_velocity_is_refused_and_changes_nothing(name, velocity, status):
    est, twin = fresh(name), fresh(name)
    warmup = circle_velocities(0.5)
    run(est, warmup)
    run(twin, warmup)
    before = est.normal.copy()
    out = est.update(velocity, DT)
    assert est.status is status
    assert est.status.refused
    np.testing.assert_array_equal(out, before)
    assert np.all(np.isfinite(out))
    # the filter memory is untouched as well: both continue identically
    more = circle_velocities(0.6)[-50:]
    np.testing.assert_array_equal(run(est, more), run(twin, more))


@pytest.mark.parametrize("dt", [0.0, -0.002, math.nan, math.inf, 1.5, None, "0.002"])
def test_bad_dt_is_refused_and_changes_nothing(name, dt):
    est = fresh(name)
    run(est, circle_velocities(0.2))
    before = est.normal.copy()
    est.update(np.array([0.1, 0.0, 0.0]), dt)
    assert est.status is UpdateStatus.BAD_DT
    np.testing.assert_array_equal(est.normal, before)


def test_valid_sample_after_a_refusal_is_used(name):
    est = fresh(name)
    est.update(np.array([math.nan, 0.0, 0.0]), DT)
    assert est.status.refused
    est.update(circle_velocities(0.01)[0], DT)
    assert est.status is UpdateStatus.OK
    assert not est.status.refused


def test_integer_and_list_velocities_are_accepted(name):
    a, b = fresh(name), fresh(name)
    a.update(np.array([1, 0, 0]), DT)
    b.update([1.0, 0.0, 0.0], DT)
    assert a.status is UpdateStatus.OK and b.status is UpdateStatus.OK
    np.testing.assert_array_equal(a.normal, b.normal)


@pytest.mark.parametrize("flip", [False, True])
def test_estimate_stays_in_the_hemisphere_of_the_initial_guess(name, flip):
    # n and -n both satisfy eq. 1; starting 80 deg from +n (or from -n) converges to the side
    # the guess is on, and never leaves the hemisphere around the guess on the way
    target = -N_TRUE if flip else N_TRUE
    n0 = rotated(target, T2, 80.0)
    est = fresh(name, n0=n0, **FAST.get(name, {}))
    estimates = run(est, circle_velocities(20.0))
    assert np.min(estimates @ n0) >= 0.0
    assert sphere_distance(estimates[-1], target) < ONE_DEG
    np.testing.assert_allclose(est.hemisphere, n0, atol=1e-15)


def test_steps_are_bounded_by_max_step_even_with_huge_gains(name):
    key = next(iter(ESTIMATORS[name].DEFAULTS))
    est = fresh(name, **{key: 1e12})
    prev = est.normal.copy()
    for v in circle_velocities(0.5) * 30.0:
        n = est.update(v, DT)
        assert sphere_distance(prev, n) <= Estimator.MAX_STEP + 1e-12
        prev = n.copy()


def test_reset_restores_initial_state(name):
    est = fresh(name)
    run(est, circle_velocities(1.0))
    est.reset([0.0, 0.0, 3.0])
    np.testing.assert_array_equal(est.normal, [0.0, 0.0, 1.0])
    assert est.status is UpdateStatus.INITIAL
    assert est.excitation == 0.0
    assert est.memory_bound(DT) == 0.0
    kept = est.normal.copy()
    est.reset()  # None: keep the estimate, forget the memory
    np.testing.assert_array_equal(est.normal, kept)


def test_excitation_is_zero_fresh_and_positive_under_planar_motion(name):
    est = fresh(name)
    assert est.excitation == 0.0
    run(est, circle_velocities(2.0))
    assert est.excitation > 0.0


def test_memory_after_motion_stops_moves_the_estimate_less_than_its_bound(name):
    est = fresh(name)
    run(est, circle_velocities(0.3))  # stop long before convergence
    bound = est.memory_bound(DT)
    stopped = est.normal.copy()
    path = run(est, np.zeros((20_000, 3)))  # 40 s without motion
    moved = max(sphere_distance(stopped, n) for n in path[::50])
    assert sphere_distance(stopped, path[-1]) <= bound + 1e-12
    assert moved <= bound + 1e-12
    # and it comes to rest: the last second moves by less than a microradian
    assert sphere_distance(path[-500], path[-1]) < 1e-6


def test_repr_names_the_estimator_and_gains(name):
    text = repr(fresh(name))
    assert type(fresh(name)).__name__ in text
    assert "status=INITIAL" in text
