"""Rotation matrices, vectorised over leading axes.

Convention: a matrix ``R_ab`` maps vectors from frame b to frame a (``v_a = R_ab @ v_b``). Euler
angles are intrinsic z-y'-x'' (yaw, pitch, roll), in radians here; config files give degrees.
"""

from __future__ import annotations

import numpy as np


def rot_y(angle_rad: np.ndarray) -> np.ndarray:
    """Rotations about +y by each angle: shape (..., 3, 3)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    out = np.zeros((*np.shape(angle_rad), 3, 3))
    out[..., 0, 0] = c
    out[..., 0, 2] = s
    out[..., 1, 1] = 1.0
    out[..., 2, 0] = -s
    out[..., 2, 2] = c
    return out


def from_yaw_pitch_roll(yaw_pitch_roll_rad: np.ndarray) -> np.ndarray:
    """Rotation matrices from intrinsic z-y'-x'' angles, shape (..., 3) -> (..., 3, 3)."""
    yaw, pitch, roll = np.moveaxis(np.asarray(yaw_pitch_roll_rad, dtype=np.float64), -1, 0)
    cy, sy, cp, sp, cr, sr = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    out = np.empty((*np.shape(yaw), 3, 3))
    out[..., 0, 0] = cy * cp
    out[..., 0, 1] = cy * sp * sr - sy * cr
    out[..., 0, 2] = cy * sp * cr + sy * sr
    out[..., 1, 0] = sy * cp
    out[..., 1, 1] = sy * sp * sr + cy * cr
    out[..., 1, 2] = sy * sp * cr - cy * sr
    out[..., 2, 0] = -sp
    out[..., 2, 1] = cp * sr
    out[..., 2, 2] = cp * cr
    return out


def rotation_between(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The smallest rotations (..., 3, 3) taking unit vectors ``source`` onto unit ``target``.

    Rodrigues' formula; where they are (nearly) opposite, a half turn about their bisector, which
    takes one exactly onto the other, or, where they are exactly opposite, about any perpendicular."""
    source, target = np.broadcast_arrays(np.asarray(source, float), np.asarray(target, float))
    v = np.cross(source, target)
    c = np.sum(source * target, axis=-1)
    opposite = c < -1.0 + 1e-9
    skew = np.zeros((*v.shape[:-1], 3, 3))
    skew[..., 0, 1], skew[..., 0, 2], skew[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    skew = skew - np.swapaxes(skew, -1, -2)
    turn = np.eye(3) + skew + skew @ skew / np.where(opposite, 1.0, 1.0 + c)[..., None, None]
    if not np.any(opposite):
        return turn
    helper = np.where(np.abs(source[..., :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    perpendicular = np.cross(source, helper)
    bisector = source + target
    length = np.linalg.norm(bisector, axis=-1, keepdims=True)
    axis = np.where(length > 1e-12, bisector / np.maximum(length, 1e-300), perpendicular)
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    half_turn = 2.0 * axis[..., :, None] * axis[..., None, :] - np.eye(3)  # pi about axis
    return np.where(opposite[..., None, None], half_turn, turn)
