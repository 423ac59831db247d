"""Quaternion and angle utilities against an independent reference (scipy's Rotation)."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from osor_estimator.angles import continue_from, hinge_angle, wrap
from osor_kinematics import quaternion as quat
from osor_kinematics.rotations import rot_y

finite = st.floats(-1.0, 1.0, allow_nan=False)
quaternions = arrays(np.float64, 4, elements=finite).filter(lambda q: np.linalg.norm(q) > 0.1).map(quat.normalize)
rotation_vectors = arrays(np.float64, 3, elements=st.floats(-3.1, 3.1, allow_nan=False))
vectors = arrays(np.float64, 3, elements=st.floats(-10.0, 10.0, allow_nan=False))


def _scipy(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(q[[1, 2, 3, 0]])  # scipy is scalar-last


@given(quaternions, quaternions)
def test_product_is_composition(a, b):
    np.testing.assert_allclose(quat.to_matrix(quat.multiply(a, b)), (_scipy(a) * _scipy(b)).as_matrix(), atol=1e-12)


@given(quaternions, vectors)
def test_matrix_and_rotation_agree_with_the_reference(q, v):
    np.testing.assert_allclose(quat.to_matrix(q), _scipy(q).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(quat.rotate(q, v), _scipy(q).apply(v), atol=1e-10)
    np.testing.assert_allclose(quat.to_matrix(quat.conjugate(q)), _scipy(q).inv().as_matrix(), atol=1e-12)


@given(quaternions)
def test_from_matrix_round_trips_with_a_positive_scalar(q):
    back = quat.from_matrix(quat.to_matrix(q))
    expected = q if q[0] >= 0 else -q
    assert back[0] >= 0.0 and abs(np.linalg.norm(back) - 1.0) < 1e-12
    if abs(q[0]) > 1e-6:  # at w = 0 both signs are the same rotation
        np.testing.assert_allclose(back, expected, atol=1e-9)
    np.testing.assert_allclose(quat.to_matrix(back), quat.to_matrix(q), atol=1e-12)


@given(rotation_vectors)
def test_exp_and_log_agree_with_the_reference_and_invert(v):
    q = quat.from_rotation_vector(v)
    np.testing.assert_allclose(quat.to_matrix(q), Rotation.from_rotvec(v).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(quat.to_rotation_vector(q), Rotation.from_rotvec(v).as_rotvec(), atol=1e-9)


def test_exp_and_log_are_exact_near_zero():
    tiny = np.array([[1e-9, -2e-9, 3e-9], [0.0, 0.0, 0.0], [1e-7, 0.0, 0.0]])
    np.testing.assert_allclose(quat.to_rotation_vector(quat.from_rotation_vector(tiny)), tiny, rtol=1e-9, atol=1e-20)
    assert np.isfinite(quat.from_rotation_vector(tiny)).all()


@given(st.floats(-20.0, 20.0, allow_nan=False), st.floats(-20.0, 20.0, allow_nan=False))
def test_wrapping_and_continuation(angle, previous):
    wrapped = wrap(angle)
    assert -np.pi < wrapped <= np.pi
    assert abs(np.sin(wrapped) - np.sin(angle)) < 1e-9 and abs(np.cos(wrapped) - np.cos(angle)) < 1e-9
    continued = continue_from(previous, wrapped)
    assert abs(continued - previous) <= np.pi + 1e-9
    assert abs(np.cos(continued - angle) - 1.0) < 1e-9


@given(st.floats(-np.pi + 1e-6, np.pi, allow_nan=False), rotation_vectors.map(lambda v: v * 0.02))
def test_hinge_angle_recovers_the_hinge_rotation_and_tolerates_misalignment(angle, wobble):
    np.testing.assert_allclose(hinge_angle(rot_y(angle)), angle, atol=1e-12)
    assert abs(wrap(hinge_angle(rot_y(angle) @ Rotation.from_rotvec(wobble).as_matrix()) - angle)) < 0.07
