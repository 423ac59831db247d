"""Rotations and the segment tree against independent formulas."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from osor_kinematics.rotations import from_yaw_pitch_roll, rot_y, rotation_between
from osor_msgs_py.layout import JOINT_CHILD_IMU, JOINT_PARENT_IMU, joint_index


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' formula, an independent reference."""
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


angles = st.floats(-np.pi, np.pi, allow_nan=False)


@given(angles, angles, angles)
def test_yaw_pitch_roll_is_intrinsic_zyx(yaw, pitch, roll):
    expected = _axis_angle(np.array([0, 0, 1.0]), yaw) @ _axis_angle(np.array([0, 1.0, 0]), pitch)
    expected = expected @ _axis_angle(np.array([1.0, 0, 0]), roll)
    np.testing.assert_allclose(from_yaw_pitch_roll(np.array([yaw, pitch, roll])), expected, atol=1e-12)
    np.testing.assert_allclose(rot_y(pitch), _axis_angle(np.array([0, 1.0, 0]), pitch), atol=1e-12)


def test_segment_orientations_are_rotations_and_follow_the_tree(kinematics, rng):
    q = rng.uniform(-1.0, 2.0, 12)
    world = kinematics.segment_orientations(q)
    np.testing.assert_allclose(world @ np.swapaxes(world, 1, 2), np.broadcast_to(np.eye(3), (13, 3, 3)), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(world), 1.0, atol=1e-12)
    for j in range(12):
        relative = world[JOINT_PARENT_IMU[j]].T @ world[JOINT_CHILD_IMU[j]]
        np.testing.assert_allclose(relative, kinematics.attach[j] @ rot_y(q[j]), atol=1e-12)


def test_flexion_moves_fingers_toward_the_palm(kinematics):
    q = np.zeros(12)
    q[joint_index("index_proximal")] = np.pi / 2
    world = kinematics.segment_orientations(q)
    index_axis = world[JOINT_CHILD_IMU[joint_index("index_proximal")]][:, 0]
    np.testing.assert_allclose(index_axis, [0, 0, -1], atol=1e-12)  # the palm side is -z (palm down)


def test_angular_velocity_matches_finite_differences(kinematics, rng):
    q = rng.uniform(-1.0, 2.0, 12)
    rate = rng.uniform(-3.0, 3.0, 12)
    dt = 1e-6
    before = kinematics.segment_orientations(q - rate * dt / 2)
    after = kinematics.segment_orientations(q + rate * dt / 2)
    skew = np.swapaxes(before, 1, 2) @ (after - before) / dt  # R^T dR/dt = [w]x, in the body frame
    numeric = np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], axis=1)
    np.testing.assert_allclose(kinematics.segment_angular_velocities(q, rate), numeric, atol=1e-5)


unit_vectors = st.tuples(angles, st.floats(-1.0, 1.0)).map(
    lambda a: np.array([np.cos(a[0]) * np.sqrt(1 - a[1] ** 2), np.sin(a[0]) * np.sqrt(1 - a[1] ** 2), a[1]])
)


@given(unit_vectors, unit_vectors)
def test_rotation_between_takes_one_vector_onto_the_other(source, target):
    for goal in (target, -source):  # any pair, and the opposite case
        rotation = rotation_between(source, goal)
        np.testing.assert_allclose(rotation @ source, goal, atol=1e-9)
        np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-9)
        assert abs(np.linalg.det(rotation) - 1.0) < 1e-9


@pytest.mark.parametrize(
    ("source", "target"),
    [  # opposite up to rounding, as hypothesis found them
        ([1.0, 0.0, 5.56219693e-08], [-1.0, 5.6655389e-16, 0.0]),
        ([1.0, 0.0, 2.46928254e-09], [-1.0, 1.2246468e-16, 0.0]),
        ([0.0, 0.0, 1.0], [0.0, 0.0, -1.0]),  # exactly opposite
    ],
)
def test_rotation_between_nearly_opposite_vectors_lands_on_the_target(source, target):
    source, target = np.array(source), np.array(target)
    rotation = rotation_between(source / np.linalg.norm(source), target / np.linalg.norm(target))
    np.testing.assert_allclose(rotation @ (source / np.linalg.norm(source)), target, atol=1e-9)
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)


def test_fingertip_pads_lie_on_the_palm_side_of_the_tips_and_face_the_way_the_fingers_flex(kinematics, rng):
    angles = rng.uniform(0.0, 1.5, (20, 12))
    pads, normals = kinematics.fingertip_pads(angles)
    tips = kinematics.fingertip_positions(angles)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=-1), 1.0)
    np.testing.assert_allclose(pads - tips, kinematics.segment_radius_m * normals, atol=1e-12)
    # A little more flexion moves each tip the way its pad faces (positive angles flex toward the palm).
    distal = [joint_index(f"{finger}_distal") for finger in ("pinky", "ring", "middle", "index", "thumb")]
    flexed = angles.copy()
    flexed[:, distal] += 1e-4
    moved = kinematics.fingertip_positions(flexed) - tips
    assert (np.einsum("nfi,nfi->nf", moved, normals) > 0.0).all()
