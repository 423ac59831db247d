"""Monotone pressure <-> joint-angle maps for the 12 chambers, vectorised over joints.

``angle = rest_angle + delta(p)`` where ``delta`` is piecewise linear through strictly increasing
knots with ``delta(0) = 0``. The forward map is resampled once onto a shared uniform pressure grid
so a 12-joint evaluation is a handful of numpy operations with no per-joint Python. Pressures
outside the knots saturate at the end angles (the response is not known there).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from osor_config import ConfigError, ConfigNode, load_config
from osor_msgs_py.layout import JOINTS, NUM_JOINTS

GRID_STEP_PA = 500.0


@dataclass(frozen=True)
class JointResponse:
    """Knots of one joint: gauge pressure (Pa) -> angle change from rest (rad)."""

    pressure_pa: np.ndarray
    delta_angle_rad: np.ndarray
    rest_angle_rad: float


class ActuatorResponse:
    """The 12 joints' quasi-static responses."""

    def __init__(self, joints: tuple[JointResponse, ...]) -> None:
        if len(joints) != NUM_JOINTS:
            raise ConfigError(f"need {NUM_JOINTS} joint responses, got {len(joints)}")
        self.joints = joints
        self.rest_angle_rad = np.array([j.rest_angle_rad for j in joints])
        low = max(j.pressure_pa[0] for j in joints)
        high = min(j.pressure_pa[-1] for j in joints)
        self._grid_start_pa = low
        self._grid_pa = np.arange(low, high + GRID_STEP_PA / 2, GRID_STEP_PA)
        # (grid, joint) table of absolute angles on the shared grid.
        self._table_rad = np.stack(
            [j.rest_angle_rad + np.interp(self._grid_pa, j.pressure_pa, j.delta_angle_rad) for j in joints], axis=1
        )
        self._columns = np.arange(NUM_JOINTS)
        self.min_angle_rad = self._table_rad[0].copy()
        self.max_angle_rad = self._table_rad[-1].copy()

    def angle_rad(self, pressure_pa: np.ndarray) -> np.ndarray:
        """Quasi-static joint angles for 12 chamber pressures (saturating outside the table)."""
        position = np.clip((pressure_pa - self._grid_start_pa) / GRID_STEP_PA, 0.0, len(self._grid_pa) - 1.0)
        lower = np.minimum(position.astype(np.intp), len(self._grid_pa) - 2)
        fraction = position - lower
        below = self._table_rad[lower, self._columns]
        above = self._table_rad[lower + 1, self._columns]
        return below + fraction * (above - below)

    def pressure_pa(self, angle_rad: np.ndarray) -> np.ndarray:
        """Chamber pressures that hold 12 target angles; targets beyond reach give the end pressures."""
        return np.array(
            [
                np.interp(angle - j.rest_angle_rad, j.delta_angle_rad, j.pressure_pa)
                for angle, j in zip(np.asarray(angle_rad, dtype=np.float64), self.joints, strict=True)
            ]
        )


def _joint_response(node: ConfigNode, rest_angle_rad: float) -> JointResponse:
    pressure_pa = np.array(node.numbers("pressure_kpa")) * 1e3
    delta_rad = np.deg2rad(node.numbers("angle_deg", length=len(pressure_pa)))
    if len(pressure_pa) < 2:
        raise node.error("pressure_kpa", "needs at least two knots")
    if np.any(np.diff(pressure_pa) <= 0):
        raise node.error("pressure_kpa", f"must increase strictly, got {(pressure_pa / 1e3).tolist()}")
    if np.any(np.diff(delta_rad) <= 0):
        raise node.error("angle_deg", "must increase strictly with pressure (the response is monotone)")
    if not pressure_pa[0] < 0.0 < pressure_pa[-1]:
        raise node.error("pressure_kpa", "must span 0 kPa (vacuum to pressure)")
    if abs(np.interp(0.0, pressure_pa, delta_rad)) > 1e-9:
        raise node.error("angle_deg", "must be 0 at 0 kPa (angles are changes from the rest pose)")
    return JointResponse(pressure_pa, delta_rad, rest_angle_rad)


def load_actuator_response(directory: Path | None = None) -> ActuatorResponse:
    """Build the response from ``actuators.yaml``: per joint, its own entry or its chamber kind's."""
    config = load_config("actuators.yaml", directory)
    responses = config.node("responses")
    rest = config.node("rest_angle_deg")
    joints = []
    for joint in JOINTS:
        key = joint.name if joint.name in responses else joint.kind.value
        rest_key = joint.name if joint.name in rest else joint.kind.value
        if key not in responses:
            raise responses.error(joint.name, f"no response for joint {joint.name} or kind {joint.kind.value}")
        rest_rad = float(np.deg2rad(rest.number(rest_key, low=-90.0, high=180.0)))
        joints.append(_joint_response(responses.node(key), rest_rad))
    return ActuatorResponse(tuple(joints))
