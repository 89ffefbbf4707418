"""Tests of ur_surface.geometry: sphere maps, eq. 2-3, Algorithms 1-2, rotation conversions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import null_space
from scipy.spatial.transform import Rotation

from ur_surface import geometry as g

RNG_SEED = 20241213


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def random_units(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def random_tangent(rng, p, scale=1.0):
    v = rng.normal(size=3) * scale
    return v - np.dot(v, p) * p


# --- eq. 2-3 --------------------------------------------------------------------------------


def test_skew_is_cross_product_and_antisymmetric():
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(50):
        w, r = rng.normal(size=3), rng.normal(size=3)
        S = g.skew(w)
        np.testing.assert_allclose(S @ r, np.cross(w, r), atol=1e-14)
        np.testing.assert_array_equal(S, -S.T)


def test_skew_writes_into_out():
    out = np.full((3, 3), np.nan)
    res = g.skew([1.0, 2.0, 3.0], out=out)
    assert res is out
    assert np.all(np.isfinite(out))


def test_contact_point_velocity_matches_eq_2():
    rng = np.random.default_rng(RNG_SEED + 1)
    for _ in range(50):
        twist = rng.normal(size=6)
        R = Rotation.random(random_state=rng).as_matrix()
        e_r = rng.normal(size=3) * 0.1
        expected = twist[:3] + g.skew(twist[3:]) @ R @ e_r
        np.testing.assert_allclose(g.contact_point_velocity(twist, R, e_r), expected, atol=1e-14)


def test_contact_point_velocity_is_tcp_velocity_without_offset():
    twist = np.array([0.1, -0.2, 0.3, 1.0, 2.0, 3.0])
    out = np.empty(3)
    res = g.contact_point_velocity(twist, np.eye(3), np.zeros(3), out=out)
    assert res is out
    np.testing.assert_array_equal(out, twist[:3])


# --- the sphere -----------------------------------------------------------------------------


def test_tangent_projector_is_symmetric_idempotent_and_kills_v():
    rng = np.random.default_rng(RNG_SEED + 2)
    for v in random_units(rng, 20):
        P = g.tangent_projector(v)
        np.testing.assert_allclose(P, P.T, atol=0)
        np.testing.assert_allclose(P @ P, P, atol=1e-14)
        np.testing.assert_allclose(P @ v, 0.0, atol=1e-15)


def test_riemannian_gradient_is_projected_euclidean_gradient():
    rng = np.random.default_rng(RNG_SEED + 3)
    for p in random_units(rng, 20):
        egrad = rng.normal(size=3)
        rg = g.riemannian_gradient(p, egrad)
        np.testing.assert_allclose(rg, g.tangent_projector(p) @ egrad, atol=1e-14)
        assert abs(np.dot(rg, p)) < 1e-14


def test_sphere_exp_stays_on_sphere_and_moves_by_the_tangent_length():
    rng = np.random.default_rng(RNG_SEED + 4)
    for p in random_units(rng, 50):
        v = random_tangent(rng, p, scale=rng.uniform(1e-9, 1.0))
        q = g.sphere_exp(p, v)
        assert abs(np.linalg.norm(q) - 1.0) < 1e-15
        assert g.sphere_distance(p, q) == pytest.approx(np.linalg.norm(v), rel=1e-9, abs=1e-15)


def test_sphere_exp_of_zero_is_identity_and_ignores_normal_component():
    p = unit([1.0, 2.0, 3.0])
    np.testing.assert_allclose(g.sphere_exp(p, np.zeros(3)), p, atol=1e-16)
    np.testing.assert_allclose(g.sphere_exp(p, 0.3 * p), p, atol=1e-15)


def test_sphere_log_inverts_exp():
    rng = np.random.default_rng(RNG_SEED + 5)
    for p in random_units(rng, 50):
        v = random_tangent(rng, p)
        v *= rng.uniform(1e-8, 3.0) / np.linalg.norm(v)  # lengths below pi
        q = g.sphere_exp(p, v)
        np.testing.assert_allclose(g.sphere_log(p, q), v, atol=1e-10)
        np.testing.assert_allclose(g.sphere_exp(p, g.sphere_log(p, q)), q, atol=1e-12)


def test_sphere_log_of_same_point_and_antipode():
    p = unit([0.3, -0.2, 0.9])
    np.testing.assert_array_equal(g.sphere_log(p, p), np.zeros(3))
    v = g.sphere_log(p, -p)
    assert np.linalg.norm(v) == pytest.approx(np.pi)
    assert abs(np.dot(v, p)) < 1e-12
    np.testing.assert_allclose(g.sphere_exp(p, v), -p, atol=1e-12)


def test_sphere_distance_known_values_and_small_angles():
    x, y = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    assert g.sphere_distance(x, y) == pytest.approx(np.pi / 2)
    assert g.sphere_distance(x, -x) == pytest.approx(np.pi)
    assert g.sphere_distance(x, x) == 0.0
    tiny = 1e-9  # arccos(dot) would lose this entirely
    q = np.array([np.cos(tiny), np.sin(tiny), 0.0])
    assert g.sphere_distance(x, q) == pytest.approx(tiny, rel=1e-6)
    assert g.sphere_distance(2.0 * x, 5.0 * y) == pytest.approx(np.pi / 2)


# --- Algorithm 1 ----------------------------------------------------------------------------


def assert_rotation(R):
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)


def test_align_z_to_vector_gives_rotation_with_target_z_keeping_reference_y():
    rng = np.random.default_rng(RNG_SEED + 6)
    for _ in range(100):
        R_ref = Rotation.random(random_state=rng).as_matrix()
        z = rng.normal(size=3) * rng.uniform(0.1, 10.0)  # not unit: normalised inside
        R = g.align_z_to_vector(z, R_ref)
        assert_rotation(R)
        np.testing.assert_allclose(R[:, 2], unit(z), atol=1e-14)
        # y_new is the reference y projected onto the plane orthogonal to z (Alg. 1, line 5-6)
        y_proj = R_ref[:, 1] - np.dot(R_ref[:, 1], unit(z)) * unit(z)
        np.testing.assert_allclose(R[:, 1], unit(y_proj), atol=1e-12)


def test_align_z_to_vector_is_identity_on_aligned_reference():
    rng = np.random.default_rng(RNG_SEED + 7)
    R_ref = Rotation.random(random_state=rng).as_matrix()
    np.testing.assert_allclose(g.align_z_to_vector(R_ref[:, 2], R_ref), R_ref, atol=1e-14)


def test_align_z_to_vector_small_tilt_is_small_rotation():
    R_ref = Rotation.from_rotvec([0.2, -0.4, 1.0]).as_matrix()
    z = Rotation.from_rotvec([0.01, 0.0, 0.0]).apply(R_ref[:, 2])
    R = g.align_z_to_vector(z, R_ref)
    angle = np.linalg.norm(Rotation.from_matrix(R @ R_ref.T).as_rotvec())
    assert angle < 0.0101


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_align_z_to_vector_falls_back_to_reference_x_when_y_is_parallel(sign):
    R_ref = Rotation.from_rotvec([0.3, 0.5, -0.7]).as_matrix()
    z = sign * R_ref[:, 1]
    R = g.align_z_to_vector(z, R_ref)
    assert_rotation(R)
    np.testing.assert_allclose(R[:, 2], z, atol=1e-15)
    np.testing.assert_allclose(R[:, 0], R_ref[:, 0], atol=1e-14)  # x kept exactly


def test_align_z_to_vector_near_degenerate_is_still_a_rotation():
    R_ref = np.eye(3)
    for eps in (1e-5, 1e-6, 9e-7, 1e-9, 1e-12):
        z = unit([eps, 1.0, 0.0])  # almost the reference y-axis
        R = g.align_z_to_vector(z, R_ref)
        assert_rotation(R)
        np.testing.assert_allclose(R[:, 2], z, atol=1e-15)


def test_align_z_to_vector_writes_into_out():
    out = np.full((3, 3), np.nan)
    assert g.align_z_to_vector([0.0, 0.0, -1.0], np.eye(3), out=out) is out
    assert_rotation(out)


def wxyz_to_matrix(q):
    w, x, y, z = q
    return Rotation.from_quat([x, y, z, w]).as_matrix()


def test_align_z_quat_wxyz_is_algorithm_1_as_a_quaternion():
    rng = np.random.default_rng(RNG_SEED + 9)
    cases = [(Rotation.random(random_state=rng).as_matrix(), rng.normal(size=3) * 3.0)
             for _ in range(200)]
    R_deg = Rotation.from_rotvec([0.3, 0.5, -0.7]).as_matrix()
    cases += [(R_deg, R_deg[:, 1]), (R_deg, -R_deg[:, 1]), (np.eye(3), [0.0, 0.0, -1.0]),
              (np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, -1.0])]  # tool pointing down: angle pi
    for R_ref, z in cases:
        q = g.align_z_quat_wxyz(*np.asarray(z, dtype=float), R_ref)
        assert q[0] >= 0.0 and abs(np.linalg.norm(q) - 1.0) < 1e-15
        np.testing.assert_allclose(wxyz_to_matrix(q), g.align_z_to_vector(z, R_ref),
                                   atol=1e-14)


def test_quat_wxyz_multiply_matches_scipy_composition():
    rng = np.random.default_rng(RNG_SEED + 10)
    for _ in range(100):
        a, b = Rotation.random(2, random_state=rng)
        qa = tuple(np.roll(a.as_quat(), 1))  # (w, x, y, z)
        qb = tuple(np.roll(b.as_quat(), 1))
        np.testing.assert_allclose(wxyz_to_matrix(g.quat_wxyz_multiply(qa, qb)),
                                   (a * b).as_matrix(), atol=1e-14)


# --- Algorithm 2 ----------------------------------------------------------------------------


def test_align_gain_matrix_eigenstructure():
    rng = np.random.default_rng(RNG_SEED + 8)
    for n in random_units(rng, 50):
        k_free, k_contact = rng.uniform(0.0, 500.0, size=2)
        K = g.align_gain_matrix(n, k_free, k_contact)
        np.testing.assert_allclose(K, K.T, atol=0)
        np.testing.assert_allclose(K @ n, k_contact * n, atol=1e-12)
        for t in null_space(n[None, :]).T:  # every t orthogonal to n is a combination of these
            np.testing.assert_allclose(K @ t, k_free * t, atol=1e-12)
        eig = np.linalg.eigvalsh(K)
        np.testing.assert_allclose(np.sort(eig), np.sort([k_free, k_free, k_contact]), atol=1e-11)
        assert eig.min() >= -1e-12


def test_align_gain_matrix_equals_corrected_printed_algorithm():
    # Algorithm 2 with the null space o of n: k_free o o^T + k_contact (I - o o^T). The printed
    # line 7 writes o^T o, which is the (2, 2) identity, not a projector onto n.
    n = unit([0.2, -0.5, 0.8])
    o = null_space(n[None, :])
    np.testing.assert_allclose(o.T @ o, np.eye(2), atol=1e-15)
    expected = 270.0 * o @ o.T + 0.0 * (np.eye(3) - o @ o.T)
    np.testing.assert_allclose(g.align_gain_matrix(n, 270.0, 0.0), expected, atol=1e-12)
    np.testing.assert_allclose(g.align_gain_matrix(-n, 270.0, 0.0), expected, atol=1e-12)


def test_align_gain_matrix_normalises_and_writes_into_out():
    out = np.empty((3, 3))
    res = g.align_gain_matrix([0.0, 0.0, 5.0], 2.0, 7.0, out=out)
    assert res is out
    np.testing.assert_allclose(out, np.diag([2.0, 2.0, 7.0]), atol=1e-15)


# --- rotation conversions against scipy ----------------------------------------------------


def special_rotations():
    rots = [Rotation.identity(), Rotation.from_rotvec([1e-9, -2e-9, 3e-10])]
    for axis in np.eye(3):
        rots += [Rotation.from_rotvec(np.pi * axis), Rotation.from_rotvec((np.pi - 1e-7) * axis)]
    rots.append(Rotation.from_rotvec(np.pi * unit([1.0, 1.0, 1.0])))
    return rots


def all_rotations():
    rng = np.random.default_rng(RNG_SEED + 9)
    return special_rotations() + list(Rotation.random(200, random_state=rng))


def same_quat(a, b, atol=1e-12):
    a, b = np.asarray(a), np.asarray(b)
    return np.allclose(a, b, atol=atol) or np.allclose(a, -b, atol=atol)


def test_matrix_and_quaternion_conversions_match_scipy():
    for rot in all_rotations():
        R, q = rot.as_matrix(), rot.as_quat()
        np.testing.assert_allclose(g.matrix_from_quat(q), R, atol=1e-14)
        qq = g.quat_from_matrix(R)
        assert qq[3] >= 0.0
        assert abs(np.linalg.norm(qq) - 1.0) < 1e-15
        assert same_quat(qq, q), (qq, q)


def test_rotvec_conversions_match_scipy():
    for rot in all_rotations():
        R, q, rv = rot.as_matrix(), rot.as_quat(), rot.as_rotvec()
        np.testing.assert_allclose(g.matrix_from_rotvec(rv), R, atol=1e-14)
        assert same_quat(g.quat_from_rotvec(rv), q)
        for got in (g.rotvec_from_quat(q), g.rotvec_from_matrix(R)):
            # same rotation (at exactly pi the sign of the vector is arbitrary)
            np.testing.assert_allclose(g.matrix_from_rotvec(got), R, atol=1e-12)
            assert np.linalg.norm(got) <= np.pi + 1e-12
            if np.linalg.norm(rv) < np.pi - 1e-6:
                np.testing.assert_allclose(got, rv, atol=1e-12)


def test_rotvec_from_quat_small_angles_keep_relative_precision():
    rv = np.array([3e-12, -1e-12, 2e-12])
    np.testing.assert_allclose(g.rotvec_from_quat(g.quat_from_rotvec(rv)), rv, rtol=1e-9)
    np.testing.assert_array_equal(g.rotvec_from_quat([0.0, 0.0, 0.0, 1.0]), np.zeros(3))
    np.testing.assert_array_equal(g.rotvec_from_quat([0.0, 0.0, 0.0, -1.0]), np.zeros(3))


def test_quat_multiply_matches_scipy_composition_and_may_alias():
    rng = np.random.default_rng(RNG_SEED + 10)
    for _ in range(100):
        a, b = Rotation.random(2, random_state=rng)
        expected = (a * b).as_quat()
        assert same_quat(g.quat_multiply(a.as_quat(), b.as_quat()), expected)
        p = a.as_quat()
        g.quat_multiply(p, b.as_quat(), out=p)  # out aliases the left operand
        assert same_quat(p, expected)


def test_array_likes_give_the_same_results_as_float_arrays():
    # the hot path reads ndarrays with tolist(); lists, tuples and int arrays take the other
    # branch and must agree
    rng = np.random.default_rng(RNG_SEED + 11)
    R = Rotation.random(random_state=rng).as_matrix()
    p, q = random_units(rng, 2)
    v = random_tangent(rng, p)
    quat = Rotation.random(random_state=rng).as_quat()
    twist = rng.normal(size=6)
    calls = [
        (g.skew, (p,)),
        (g.contact_point_velocity, (twist, R, v)),
        (g.sphere_exp, (p, v)),
        (g.sphere_log, (p, q)),
        (g.sphere_distance, (p, q)),
        (g.riemannian_gradient, (p, v)),
        (g.align_z_to_vector, (q, R)),
        (g.align_gain_matrix, (p, 3.0, 7.0)),
        (g.quat_multiply, (quat, quat)),
        (g.matrix_from_quat, (quat,)),
        (g.quat_from_matrix, (R,)),
        (g.quat_from_rotvec, (v,)),
        (g.rotvec_from_quat, (quat,)),
        (g.matrix_from_rotvec, (v,)),
        (g.rotvec_from_matrix, (R,)),
    ]
    for fn, args in calls:
        expected = fn(*args)
        as_lists = [a.tolist() if isinstance(a, np.ndarray) else a for a in args]
        as_tuples = [tuple(map(tuple, a)) if isinstance(a, np.ndarray) and a.ndim == 2
                     else tuple(a) if isinstance(a, np.ndarray) else a for a in args]
        for variant in (as_lists, as_tuples):
            np.testing.assert_array_equal(fn(*variant), expected, err_msg=fn.__name__)
    np.testing.assert_array_equal(g.skew(np.array([1, 2, 3])), g.skew([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(g.align_z_to_vector(np.array([0, 0, 2]), np.eye(3, dtype=int)),
                                  np.eye(3))


# --- the scalar rotation helpers agree with scipy ---------------------------------------------


def test_scalar_quaternion_helpers_match_scipy():
    rng = np.random.default_rng(6)
    pose = np.zeros(6)
    for _ in range(200):
        rv = Rotation.random(random_state=rng).as_rotvec() * rng.uniform(0.0, 1.0)
        if rng.uniform() < 0.1:
            rv *= 1e-10  # near identity
        pose[3:] = rv
        q = g.quat_wxyz_from_rotvec(*pose[3:])
        x, y, z, w = Rotation.from_rotvec(rv).as_quat()
        assert np.allclose(q, (w, x, y, z), atol=1e-12) or np.allclose(q, (-w, -x, -y, -z),
                                                                        atol=1e-12)
        z_axis = Rotation.from_rotvec(rv).as_matrix()[:, 2]
        np.testing.assert_allclose(g.quat_wxyz_z_axis(q), z_axis, atol=1e-12)
        out = np.array(g.rotvec_from_quat_wxyz(q, *pose[3:]))
        assert (Rotation.from_rotvec(out) * Rotation.from_rotvec(rv).inv()).magnitude() < 1e-9
        assert np.linalg.norm(out - rv) < 1e-9  # the equivalent closest to the given one
        other = Rotation.random(random_state=rng)
        pose2 = np.r_[0, 0, 0, other.as_rotvec()]
        expected = (other * Rotation.from_rotvec(rv).inv()).magnitude()
        assert g.quat_wxyz_angle(q, g.quat_wxyz_from_rotvec(*pose2[3:])) == pytest.approx(
            expected, abs=1e-7)


def test_closest_rotvec_keeps_a_stream_continuous_and_nan_fails_closed():
    r = np.array([np.pi - 1e-4, 0.0, 0.0])
    alt = g.closest_rotvec(*r, -(np.pi - 1e-4), 0.0, 0.0)
    assert Rotation.from_rotvec(alt).approx_equal(Rotation.from_rotvec(r))
    assert alt[0] < 0
    assert g.closest_rotvec(*r, *r) == tuple(r)
    nan_q = g.quat_wxyz_from_rotvec(np.nan, 0.0, 0.0)
    assert all(np.isnan(nan_q))
    assert not g.quat_wxyz_angle(nan_q, (1.0, 0.0, 0.0, 0.0)) <= 1.0
