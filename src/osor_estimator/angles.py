"""Angle utilities: wrapping, continuation beyond +-pi, and a hinge angle from a rotation."""

from __future__ import annotations

import numpy as np


def wrap(angle_rad: np.ndarray) -> np.ndarray:
    """Angles mapped to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(angle_rad, dtype=np.float64), 2.0 * np.pi)


def continue_from(previous_rad: np.ndarray, wrapped_rad: np.ndarray) -> np.ndarray:
    """The angle equal to ``wrapped_rad`` modulo 2 pi that is nearest to ``previous_rad``:
    how a continuous (unwrapped) angle follows a wrapped measurement through +-pi."""
    return previous_rad + wrap(wrapped_rad - previous_rad)


def hinge_angle(rotation: np.ndarray) -> np.ndarray:
    """The angle about +y of the rotation about +y nearest to ``rotation`` (..., 3, 3), in (-pi, pi].

    A joint's relative rotation is ``rot_y(q)`` only if the model is exact; the projection
    ``atan2(R02 - R20, R00 + R22)`` is the least-squares hinge angle of any rotation."""
    r = np.asarray(rotation, dtype=np.float64)
    return np.arctan2(r[..., 0, 2] - r[..., 2, 0], r[..., 0, 0] + r[..., 2, 2])
