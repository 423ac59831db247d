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
