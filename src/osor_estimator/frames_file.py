"""Fitted joint frames on disk: one YAML file the driver can load instead of kinematics.yaml's."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from osor_config import read_config
from osor_kinematics import quaternion as quat
from osor_msgs_py.layout import JOINT_NAMES

from .frames import JointFrames

_SIDES = ("parent_from_sensor", "child_from_sensor")


def save_joint_frames(frames: JointFrames, path: Path, note: str) -> None:
    """Each joint's two chip-to-joint rotations as rotation vectors in degrees."""
    joints = {}
    for j, name in enumerate(JOINT_NAMES):
        joints[name] = {
            f"{side}_rotvec_deg": [
                round(float(v), 6)
                for v in np.rad2deg(quat.to_rotation_vector(quat.from_matrix(getattr(frames, side)[j])))
            ]
            for side in _SIDES
        }
    header = f"# Joint frames fitted by `osor calibrate` (osor_estimator.calibration).\n# {note}\n"
    path.write_text(header + yaml.safe_dump({"joints": joints}, sort_keys=False), encoding="utf-8")


def load_joint_frames(path: Path, nominal: JointFrames) -> JointFrames:
    """Frames from ``path``; the lever arms stay the configured ones. Errors name the key."""
    joints = read_config(path).node("joints")
    missing = [name for name in JOINT_NAMES if name not in joints]
    if missing:
        raise joints.error(missing[0], "missing")
    rotations = {
        side: np.array(
            [
                quat.to_matrix(
                    quat.from_rotation_vector(np.deg2rad(joints.node(name).numbers(f"{side}_rotvec_deg", length=3)))
                )
                for name in JOINT_NAMES
            ]
        )
        for side in _SIDES
    }
    return JointFrames(
        rotations["parent_from_sensor"], rotations["child_from_sensor"], nominal.parent_lever_m, nominal.child_lever_m
    )
