"""Fitted joint frames on disk: one YAML file the driver can load instead of kinematics.yaml's.

Per joint: the telemetry slots of its parent and child IMU by name (``parent_imu``, ``child_imu``;
optional, the layout's by default: a hand whose IMUs are wired to other slots names them here) and
the two chip-to-joint rotations as rotation vectors in degrees. The lever arms are the
kinematics'.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from osor_config import read_config
from osor_kinematics import HandKinematics
from osor_kinematics import quaternion as quat
from osor_msgs_py.layout import IMU_NAMES, JOINT_NAMES

from .frames import JointFrames

_SIDES = ("parent_from_sensor", "child_from_sensor")
_TOPOLOGY = ("parent_imu", "child_imu")


def save_joint_frames(frames: JointFrames, path: Path, note: str) -> None:
    """Each joint's two IMUs and its two chip-to-joint rotations."""
    joints = {}
    for j, name in enumerate(JOINT_NAMES):
        joints[name] = {side: IMU_NAMES[getattr(frames, side)[j]] for side in _TOPOLOGY} | {
            f"{side}_rotvec_deg": [
                round(float(v), 6)
                for v in np.rad2deg(quat.to_rotation_vector(quat.from_matrix(getattr(frames, side)[j])))
            ]
            for side in _SIDES
        }
    header = f"# Joint frames fitted by `osor calibrate` (osor_estimator.calibration).\n# {note}\n"
    path.write_text(header + yaml.safe_dump({"joints": joints}, sort_keys=False), encoding="utf-8")


def load_joint_frames(path: Path, kinematics: HandKinematics) -> JointFrames:
    """Frames from ``path``, lever arms from ``kinematics``. Errors name the key (and a file read
    this way cannot hide a misspelt key)."""
    document = read_config(path)
    joints = document.node("joints")
    missing = [name for name in JOINT_NAMES if name not in joints]
    if missing:
        raise joints.error(missing[0], "missing")
    nominal = JointFrames.from_kinematics(kinematics)
    entries = [joints.node(name) for name in JOINT_NAMES]
    topology = tuple(
        np.array([_imu_index(entry, side) if side in entry else default[j] for j, entry in enumerate(entries)])
        for side, default in zip(_TOPOLOGY, (nominal.parent_imu, nominal.child_imu), strict=True)
    )
    for j, entry in enumerate(entries):
        if topology[0][j] == topology[1][j]:
            raise entry.error("child_imu", f"{IMU_NAMES[topology[1][j]]} is also the joint's parent_imu")
    rotations = {
        side: np.array(
            [
                quat.to_matrix(quat.from_rotation_vector(np.deg2rad(entry.numbers(f"{side}_rotvec_deg", length=3))))
                for entry in entries
            ]
        )
        for side in _SIDES
    }
    document.check_unknown_keys()
    return JointFrames(
        rotations["parent_from_sensor"], rotations["child_from_sensor"], nominal.parent_lever_m, nominal.child_lever_m
    ).rewired(*topology)


def _imu_index(entry, side: str) -> int:
    name = entry.string(side)
    if name not in IMU_NAMES:
        raise entry.error(side, f"unknown IMU {name!r}; valid: {', '.join(IMU_NAMES)}")
    return IMU_NAMES.index(name)
