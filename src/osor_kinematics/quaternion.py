"""Unit quaternions, vectorised over leading axes.

Convention: ``q = (w, x, y, z)`` (scalar first, Hamilton product); ``q`` rotates frame-b vectors
into frame a like the matrix ``R_ab`` of ``osor_kinematics.rotations`` (``v_a = q v_b q*``).
"""

from __future__ import annotations

import numpy as np

#: Below this rotation angle (rad) exp/log use their Taylor series (no 0/0).
_SMALL_ANGLE_RAD = 1e-6


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a b`` (..., 4)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def conjugate(q: np.ndarray) -> np.ndarray:
    """The inverse of a unit quaternion."""
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def normalize(q: np.ndarray) -> np.ndarray:
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    out = np.empty((*np.shape(w), 3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def from_matrix(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) with w >= 0 from rotation matrices (Shepperd): each row of the
    symmetric matrix ``K`` is 4 |q_k| q, so the row with the largest diagonal never divides by a
    small number."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.moveaxis(np.asarray(rotation, float), (-2, -1), (0, 1))
    k = np.stack(
        [
            np.stack([1 + r00 + r11 + r22, r21 - r12, r02 - r20, r10 - r01], -1),
            np.stack([r21 - r12, 1 + r00 - r11 - r22, r01 + r10, r02 + r20], -1),
            np.stack([r02 - r20, r01 + r10, 1 - r00 + r11 - r22, r12 + r21], -1),
            np.stack([r10 - r01, r02 + r20, r12 + r21, 1 - r00 - r11 + r22], -1),
        ],
        axis=-2,
    )
    diagonal = np.diagonal(k, axis1=-2, axis2=-1)
    best = np.take_along_axis(k, np.argmax(diagonal, axis=-1)[..., None, None], axis=-2)[..., 0, :]
    q = normalize(best)
    return np.where(q[..., :1] < 0.0, -q, q)


def from_rotation_vector(rotation_vector: np.ndarray) -> np.ndarray:
    """exp: the unit quaternion turning by |v| about v/|v| (..., 3) -> (..., 4)."""
    v = np.asarray(rotation_vector, dtype=np.float64)
    angle = np.linalg.norm(v, axis=-1)
    half = 0.5 * angle
    small = angle < _SMALL_ANGLE_RAD
    scale = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / np.where(small, 1.0, angle))
    return np.concatenate([np.cos(half)[..., None], v * scale[..., None]], axis=-1)


def to_rotation_vector(q: np.ndarray) -> np.ndarray:
    """log: the rotation vector (..., 3) of a unit quaternion, the shorter of the two ways round."""
    q = np.where(q[..., :1] < 0.0, -q, q)
    w = np.clip(q[..., 0], -1.0, 1.0)
    sine = np.linalg.norm(q[..., 1:], axis=-1)
    angle = 2.0 * np.arctan2(sine, w)
    small = sine < 0.5 * _SMALL_ANGLE_RAD
    scale = np.where(small, 2.0 / np.where(w == 0.0, 1.0, w), angle / np.where(small, 1.0, sine))
    return q[..., 1:] * scale[..., None]


def rotate(q: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """``q v q*`` for 3-vectors (..., 3), without forming matrices."""
    u, w = q[..., 1:], q[..., :1]
    t = 2.0 * np.cross(u, vector)
    return vector + w * t + np.cross(u, t)
