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

    Built from an orthonormal pair: ``e2``, the unit part of ``target`` perpendicular to ``source``,
    the axis ``source x e2`` and the angle ``atan2(|target_perp|, source . target)``, so that the
    result is a rotation to rounding and lands on ``target`` at any angle, nearly opposite vectors
    included (Rodrigues' ``1 / (1 + c)`` and a half turn about the bisector both lose their
    precision there). Exactly opposite vectors turn about a perpendicular chosen from the axes."""
    source, target = np.broadcast_arrays(np.asarray(source, float), np.asarray(target, float))
    c = np.sum(source * target, axis=-1)
    perpendicular = target - c[..., None] * source
    length = np.linalg.norm(perpendicular, axis=-1)
    helper = np.where(np.abs(source[..., :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    fallback = helper - np.sum(helper * source, axis=-1, keepdims=True) * source
    e2 = np.where((length > 1e-300)[..., None], perpendicular, fallback)
    e2 = e2 - np.sum(e2 * source, axis=-1, keepdims=True) * source  # perpendicular to rounding
    e2 /= np.linalg.norm(e2, axis=-1, keepdims=True)
    axis = np.cross(source, e2)
    angle = np.arctan2(length, c)
    skew = np.zeros((*axis.shape[:-1], 3, 3))
    skew[..., 0, 1], skew[..., 0, 2], skew[..., 1, 2] = -axis[..., 2], axis[..., 1], -axis[..., 0]
    skew = skew - np.swapaxes(skew, -1, -2)
    sine, versine = np.sin(angle)[..., None, None], (1.0 - np.cos(angle))[..., None, None]
    return np.eye(3) + sine * skew + versine * (skew @ skew)
