"""From joint-angle targets to chamber pressures, and smooth transitions between pressure vectors.

The angle -> pressure map is the actuator response's inverse (osor_actuator), which the AOB model
(issue 3) and closed-loop calibration will refine behind the same call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_actuator import ActuatorResponse
from osor_msgs_py.layout import JOINT_NAMES

from .library import Gesture


@dataclass(frozen=True)
class PressurePlan:
    """Pressures for a gesture and the joints whose targets lie beyond the hand's reach."""

    gesture: str
    pressure_pa: np.ndarray
    unreachable: tuple[str, ...]

    def summary(self) -> str:
        text = f"{self.gesture}: {np.count_nonzero(np.abs(self.pressure_pa) > 500.0)} chambers pressurised"
        if self.unreachable:
            text += f"; beyond reach, held at the limit: {', '.join(self.unreachable)}"
        return text


def plan_gesture(gesture: Gesture, response: ActuatorResponse) -> PressurePlan:
    """Chamber pressures that hold ``gesture``'s targets (quasi-static, no load)."""
    target = gesture.resolved_targets(response.rest_angle_rad)
    tolerance = 1e-9
    beyond = (target < response.min_angle_rad - tolerance) | (target > response.max_angle_rad + tolerance)
    unreachable = tuple(JOINT_NAMES[i] for i in np.flatnonzero(beyond))
    return PressurePlan(gesture.name, response.pressure_pa(target), unreachable)


@dataclass(frozen=True)
class PressureRamp:
    """A smooth (smoothstep) transition from one pressure vector to another over ``duration_s``."""

    start_pa: np.ndarray
    end_pa: np.ndarray
    start_time_s: float
    duration_s: float

    def at(self, time_s: float) -> np.ndarray:
        """Pressures at ``time_s``; the end pressures from ``start_time_s + duration_s`` on."""
        if self.duration_s <= 0.0:
            return self.end_pa
        x = np.clip((time_s - self.start_time_s) / self.duration_s, 0.0, 1.0)
        blend = x * x * (3.0 - 2.0 * x)
        return self.start_pa + blend * (self.end_pa - self.start_pa)

    def finished(self, time_s: float) -> bool:
        return time_s >= self.start_time_s + self.duration_s
