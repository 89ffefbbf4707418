"""Sphere and rotation geometry: the one place for this maths (pure functions, numpy only).

Conventions (see ``docs/design.md``):

- Vectors are ``(3,)`` float arrays, base frame unless a name says otherwise.
- Rotation matrices ``R_a_b`` have the axes of frame ``a`` as columns, expressed in ``b``.
- Quaternions: unit, Hamilton product, ``q`` and ``-q`` the same rotation. The convention is
  **scalar first** ``(w, x, y, z)``: the ``*_wxyz`` functions of
  :mod:`~ur_surface.geometry.quat_wxyz`, on tuples of Python floats, are what the per-tick
  code uses (guards, limiter, Algorithm 1, the compliant pose). Scalar last ``(x, y, z, w)``
  is scipy's order (``Rotation.as_quat``); it is kept only where a quaternion meets scipy or
  the paper's ``(eps, eta)``: the array conversions of :mod:`~ur_surface.geometry.rotation`,
  named ``*_xyzw`` (tested against ``Rotation``), and the admittance's state ``q_e``. Every
  function that takes or returns a quaternion names its order; the unsuffixed
  ``quat_multiply``, ``matrix_from_quat``, ``quat_from_matrix``, ``quat_from_rotvec``,
  ``rotvec_from_quat`` are older names of the ``*_xyzw`` functions, kept for existing callers.
- Rotation vectors are axis * angle [rad] (UR's pose convention).

Per-tick use: every function that returns an array takes ``out=`` so the servo loop can work
on preallocated arrays; the functions work on Python floats internally because, on ``(3,)``
arrays, that is several times faster than numpy ufunc calls (``tools/bench.py`` prints both).
Inputs are trusted here (no shape or finiteness checks: this is the hot path); the callers that
face the outside world (estimators, controller, safety) validate.

The rotation conversions (``quat_*``, ``matrix_from_*``, ``rotvec_from_*``) exist because
``scipy.spatial.transform.Rotation`` costs 10-40 us per conversion, a large part of the 2 ms
budget per tick; everywhere off the hot path use ``Rotation``. Each conversion is tested
against ``Rotation`` in ``tests/test_geometry.py``.
"""

from ur_surface.geometry.align import (
    ALIGN_DEGENERATE_SIN,
    align_gain_matrix,
    align_z_quat_wxyz,
    align_z_to_vector,
)
from ur_surface.geometry.quat_wxyz import (
    closest_rotvec,
    quat_wxyz_angle,
    quat_wxyz_from_rotvec,
    quat_wxyz_multiply,
    quat_wxyz_slerp_toward,
    quat_wxyz_z_axis,
    rotvec_from_quat_wxyz,
    vector_angle,
)
from ur_surface.geometry.rotation import (
    matrix_from_quat,
    matrix_from_quat_wxyz,
    matrix_from_quat_xyzw,
    matrix_from_rotvec,
    quat_from_matrix,
    quat_from_rotvec,
    quat_multiply,
    quat_xyzw_from_matrix,
    quat_xyzw_from_rotvec,
    quat_xyzw_multiply,
    rotvec_from_matrix,
    rotvec_from_quat,
    rotvec_from_quat_xyzw,
)
from ur_surface.geometry.sphere import (
    contact_point_velocity,
    riemannian_gradient,
    skew,
    sphere_distance,
    sphere_exp,
    sphere_log,
    tangent_projector,
)

__all__ = [
    "ALIGN_DEGENERATE_SIN",
    "align_gain_matrix",
    "align_z_quat_wxyz",
    "align_z_to_vector",
    "closest_rotvec",
    "contact_point_velocity",
    "matrix_from_quat",
    "matrix_from_quat_wxyz",
    "matrix_from_quat_xyzw",
    "matrix_from_rotvec",
    "quat_from_matrix",
    "quat_from_rotvec",
    "quat_multiply",
    "quat_wxyz_angle",
    "quat_wxyz_from_rotvec",
    "quat_wxyz_multiply",
    "quat_wxyz_slerp_toward",
    "quat_wxyz_z_axis",
    "quat_xyzw_from_matrix",
    "quat_xyzw_from_rotvec",
    "quat_xyzw_multiply",
    "riemannian_gradient",
    "rotvec_from_matrix",
    "rotvec_from_quat",
    "rotvec_from_quat_wxyz",
    "rotvec_from_quat_xyzw",
    "skew",
    "sphere_distance",
    "sphere_exp",
    "sphere_log",
    "tangent_projector",
    "vector_angle",
]

