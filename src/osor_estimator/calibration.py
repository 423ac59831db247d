"""Hinge axes and zero offsets of every joint from a short recorded motion.

The configured mountings (``kinematics.yaml``) are what the IMUs should be; a printed hand's chips
sit a few degrees off. Two facts of a hinge fix each joint's frames from data:

* **Axes** (Seel et al., "Joint axis and position estimation from inertial measurement data by
  exploiting kinematic constraints", 2012): a hinge only adds rotation about its axis, so the parts
  of the two IMUs' angular rates perpendicular to it have equal magnitude,
  ``|w_p x j_p| = |w_c x j_c|``, at every instant. Gauss-Newton over the two unit axes (in the chip
  frames), started from the configured ones, vectorised over the 12 joints.
* **Zero offsets**: with the axes known, the angle about them still needs a reference — a span of
  the recording where the joint angles are known (for example the vented hand at its printed rest
  angles), whose measured gravity angles give each joint's offset.

The result is a ``JointFrames``: each side's configured frame turned by the smallest rotation that
maps the estimated axis onto y, the child side then turned about y by the offset.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_kinematics.rotations import rotation_between
from osor_msgs_py.layout import NUM_JOINTS

from .angles import wrap
from .frames import JointFrames

_AXIS_Y = np.array([0.0, 1.0, 0.0])
#: Samples whose perpendicular rate is below this (rad/s) carry no axis information.
_MIN_PERPENDICULAR_RATE_RAD_S = 0.05


@dataclass(frozen=True)
class CalibrationResult:
    frames: JointFrames
    parent_axis: np.ndarray  # (12, 3) hinge axis in the parent chip's frame
    child_axis: np.ndarray  # (12, 3) hinge axis in the child chip's frame
    axis_change_rad: np.ndarray  # (12, 2) angle between configured and estimated axis, parent and child side
    zero_offset_rad: np.ndarray  # (12,) measured minus known angle at the reference
    residual_rms_rad_s: np.ndarray  # (12,) of the axis constraint after the fit

    def summary(self) -> str:
        worst = int(np.argmax(self.axis_change_rad.max(axis=1)))
        return (
            f"axes moved by up to {np.rad2deg(self.axis_change_rad.max()):.2f} deg (joint {worst}), "
            f"zero offsets up to {np.rad2deg(np.abs(self.zero_offset_rad).max()):.2f} deg, "
            f"constraint residual {self.residual_rms_rad_s.max():.4f} rad/s RMS at worst"
        )


def _perpendicular_basis(axis: np.ndarray) -> np.ndarray:
    """(..., 3, 2): two unit vectors perpendicular to each unit ``axis`` and to each other."""
    helper = np.where(np.abs(axis[..., :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    first = np.cross(helper, axis)
    first /= np.linalg.norm(first, axis=-1, keepdims=True)
    return np.stack([first, np.cross(axis, first)], axis=-1)


def _perpendicular_rate(rate: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|w x j| (12, T) and its gradient with respect to j (12, T, 3)."""
    cross = np.cross(rate, axis[:, None, :])
    norm = np.linalg.norm(cross, axis=-1)
    along = np.sum(rate * axis[:, None, :], axis=-1)
    gradient = axis[:, None, :] * np.sum(rate * rate, axis=-1)[..., None] - rate * along[..., None]
    return norm, gradient / np.maximum(norm, 1e-9)[..., None]


def fit_hinge_axes(
    gyro_rad_s: np.ndarray,
    usable: np.ndarray,
    parent_axis: np.ndarray,
    child_axis: np.ndarray,
    topology: tuple[np.ndarray, np.ndarray],
    *,
    iterations: int = 15,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss-Newton for the 12 axis pairs from gyro samples (T, 13, 3) with ``usable`` (T, 13);
    ``topology``: each joint's parent and child IMU.

    Returns the parent and child axes (12, 3) in the chip frames and the RMS residual (12,)."""
    parent_imu, child_imu = topology
    rate_p = np.swapaxes(gyro_rad_s[:, parent_imu], 0, 1)  # (12, T, 3)
    rate_c = np.swapaxes(gyro_rad_s[:, child_imu], 0, 1)
    both = (usable[:, parent_imu] & usable[:, child_imu]).T  # (12, T)
    axes = [parent_axis / np.linalg.norm(parent_axis, axis=-1, keepdims=True), child_axis.copy()]
    axes[1] = axes[1] / np.linalg.norm(axes[1], axis=-1, keepdims=True)
    residual = np.zeros(both.shape)
    for _ in range(iterations):
        norm_p, grad_p = _perpendicular_rate(rate_p, axes[0])
        norm_c, grad_c = _perpendicular_rate(rate_c, axes[1])
        weight = both & (np.minimum(norm_p, norm_c) > _MIN_PERPENDICULAR_RATE_RAD_S)
        residual = np.where(weight, norm_p - norm_c, 0.0)
        basis_p, basis_c = _perpendicular_basis(axes[0]), _perpendicular_basis(axes[1])
        jacobian = np.concatenate([grad_p @ basis_p, -(grad_c @ basis_c)], axis=-1) * weight[..., None]  # (12,T,4)
        normal = np.swapaxes(jacobian, 1, 2) @ jacobian + 1e-9 * np.eye(4)
        step = -np.linalg.solve(normal, (np.swapaxes(jacobian, 1, 2) @ residual[..., None]))[..., 0]
        for side, basis, delta in ((0, basis_p, step[:, :2]), (1, basis_c, step[:, 2:])):
            moved = axes[side] + (basis @ delta[..., None])[..., 0]
            axes[side] = moved / np.linalg.norm(moved, axis=-1, keepdims=True)
    count = np.maximum(np.count_nonzero(residual, axis=1), 1)
    return axes[0], axes[1], np.sqrt(np.sum(residual**2, axis=1) / count)


def calibrate(
    nominal: JointFrames,
    gyro_rad_s: np.ndarray,
    accel_m_s2: np.ndarray,
    valid: np.ndarray,
    *,
    reference: np.ndarray,
    reference_angle_rad: np.ndarray,
) -> CalibrationResult:
    """Frames fitted to a recording: samples (T, 13, 3) in the chip frames, ``valid`` (T, 13);
    ``reference`` (T,) marks the samples where the joints held ``reference_angle_rad`` (12,)."""
    if not np.any(reference):
        raise ValueError("calibration needs reference samples where the joint angles are known")
    finite = valid & np.isfinite(gyro_rad_s).all(axis=-1) & np.isfinite(accel_m_s2).all(axis=-1)
    # The configured axes: the rows of the frames that map chip vectors onto the joint's y.
    parent_axis, child_axis, residual = fit_hinge_axes(
        gyro_rad_s,
        finite,
        nominal.parent_from_sensor[:, 1, :],
        nominal.child_from_sensor[:, 1, :],
        (nominal.parent_imu, nominal.child_imu),
    )
    parent = rotation_between((nominal.parent_from_sensor @ parent_axis[..., None])[..., 0], _AXIS_Y)
    parent = parent @ nominal.parent_from_sensor
    child = rotation_between((nominal.child_from_sensor @ child_axis[..., None])[..., 0], _AXIS_Y)
    child = child @ nominal.child_from_sensor
    # Zero offsets: the mean in-plane force directions over the reference span.
    parent_imu, child_imu = nominal.parent_imu, nominal.child_imu
    at_rest = reference & finite[:, parent_imu].all(axis=1) & finite[:, child_imu].all(axis=1)
    force_p = (parent @ accel_m_s2[at_rest][:, parent_imu][..., None])[..., 0].mean(axis=0)
    force_c = (child @ accel_m_s2[at_rest][:, child_imu][..., None])[..., 0].mean(axis=0)
    measured = np.arctan2(-force_p[:, 2], force_p[:, 0]) - np.arctan2(-force_c[:, 2], force_c[:, 0])
    offset = wrap(measured - reference_angle_rad)
    c, s = np.cos(offset), np.sin(offset)
    turn = np.zeros((NUM_JOINTS, 3, 3))
    turn[:, 0, 0], turn[:, 0, 2], turn[:, 1, 1], turn[:, 2, 0], turn[:, 2, 2] = c, s, 1.0, -s, c
    child = turn @ child
    change = np.stack(
        [
            np.arccos(np.clip(np.sum(parent_axis * nominal.parent_from_sensor[:, 1, :], axis=1), -1.0, 1.0)),
            np.arccos(np.clip(np.sum(child_axis * nominal.child_from_sensor[:, 1, :], axis=1), -1.0, 1.0)),
        ],
        axis=1,
    )
    frames = JointFrames(parent, child, nominal.parent_lever_m, nominal.child_lever_m, parent_imu, child_imu)
    return CalibrationResult(frames, parent_axis, child_axis, change, offset, residual)
