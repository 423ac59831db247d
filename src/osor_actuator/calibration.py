"""A printed hand's fitted actuator parameters on disk (written by ``osor calibrate --actuators``).

Per joint (and its chamber, same index): the rest angle (the printed pre-bend), a stiffness factor
on the nominal effective modulus, the closing factor (the closing side's stiffness relative to the
opening side's) and a hysteresis factor on the nominal play operator's weights. ``load_hand_model``
and ``load_hysteresis`` take one and build that print instead of the nominal design.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from osor_config import read_config
from osor_msgs_py.layout import JOINT_NAMES, NUM_JOINTS

from .hand import DISTAL, PALMS, PROXIMAL, HandModel

#: Each joint's keys and the bounds its values must lie in (beyond them the fit or the file is wrong).
PARAMETER_RANGES = {
    "rest_angle_deg": (-90.0, 180.0),
    "stiffness_factor": (0.3, 3.0),
    "closing_factor": (0.05, 20.0),
    "hysteresis_factor": (0.0, 3.0),
}


@dataclass(frozen=True)
class ActuatorCalibration:
    """Fitted parameters, (12,) each in joint order (osor_msgs_py.layout)."""

    rest_angle_rad: np.ndarray
    stiffness_factor: np.ndarray
    closing_factor: np.ndarray
    hysteresis_factor: np.ndarray

    def __post_init__(self) -> None:
        for name in ("rest_angle_rad", "stiffness_factor", "closing_factor", "hysteresis_factor"):
            values = np.asarray(getattr(self, name), dtype=np.float64)
            if values.shape != (NUM_JOINTS,) or not np.isfinite(values).all():
                raise ValueError(f"{name} must be {NUM_JOINTS} finite values, got {values!r}")
            object.__setattr__(self, name, values)


def calibration_of(model: HandModel, nominal: HandModel) -> ActuatorCalibration:
    """What a perfect fit of ``model`` (a print: one built with a manufacturing spread, as the
    simulator's hand is) against the ``nominal`` design would give: its rest angles, its moduli
    relative to the design's and its closing factors; hysteresis factor 1 (a print has the
    design's operator)."""
    stiffness, closing = np.empty(NUM_JOINTS), np.empty(NUM_JOINTS)
    for joints, bank, design in (
        (PROXIMAL, model.proximal, nominal.proximal),
        (DISTAL, model.distal, nominal.distal),
        (PALMS, model.palm, nominal.palm),
    ):
        stiffness[joints] = bank.g.E / design.g.E
        closing[joints] = bank.closing_factor
    return ActuatorCalibration(model.rest_angle_rad, stiffness, closing, np.ones(NUM_JOINTS))


def save_actuator_calibration(calibration: ActuatorCalibration, path: Path, note: str) -> None:
    """One block per joint, in degrees and plain factors; ``note`` goes into the header."""
    joints = {
        name: {
            "rest_angle_deg": round(float(np.rad2deg(calibration.rest_angle_rad[j])), 4),
            "stiffness_factor": round(float(calibration.stiffness_factor[j]), 5),
            "closing_factor": round(float(calibration.closing_factor[j]), 5),
            "hysteresis_factor": round(float(calibration.hysteresis_factor[j]), 4),
        }
        for j, name in enumerate(JOINT_NAMES)
    }
    header = "# Actuator parameters fitted by `osor calibrate --actuators` (osor_actuator.fit).\n"
    header += "".join(f"# {line}\n" for line in note.splitlines())
    path.write_text(header + yaml.safe_dump({"joints": joints}, sort_keys=False), encoding="utf-8")


def load_actuator_calibration(path: Path) -> ActuatorCalibration:
    """The calibration in ``path``; a ConfigError names the file, the joint and the key."""
    config = read_config(path)
    joints = config.node("joints")
    unknown = [name for name in joints if name not in JOINT_NAMES]
    if unknown:
        raise joints.error(str(unknown[0]), f"is not a joint; joints: {', '.join(JOINT_NAMES)}")
    missing = [name for name in JOINT_NAMES if name not in joints]
    if missing:
        raise joints.error(missing[0], "missing")
    columns = {key: [] for key in PARAMETER_RANGES}
    for name in JOINT_NAMES:
        joint = joints.node(name)
        for key, (low, high) in PARAMETER_RANGES.items():
            columns[key].append(joint.number(key, low=low, high=high))
    config.check_unknown_keys()
    return ActuatorCalibration(
        np.deg2rad(columns["rest_angle_deg"]),
        np.array(columns["stiffness_factor"]),
        np.array(columns["closing_factor"]),
        np.array(columns["hysteresis_factor"]),
    )
