"""Pressure-angle curves of the hand model, as plain arrays for tables, JSON and plots.

The sweeps reproduce the paper's experiments: Fig. 8(b) pressurises both chambers of every finger
(and the palms) together over -50..140 kPa; Fig. 7(d)/(e) load one actuator and unload it again,
which shows the hysteresis loop, and pressurise only the proximal or only the distal chamber of a
finger.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_msgs_py.layout import JOINTS, NUM_JOINTS, joint_index

from .hand import HandModel
from .hysteresis import PlayHysteresis


@dataclass(frozen=True)
class Sweep:
    """Joint angles (P, 12) at each of P pressure vectors (P, 12), with saturation flags."""

    pressure_pa: np.ndarray
    angle_rad: np.ndarray
    saturated: np.ndarray


def chambers_of(joint: str) -> list[int]:
    """The chambers pressurised to move ``joint`` on its own: its own chamber."""
    return [joint_index(joint)]


def finger_of(joint: str) -> list[int]:
    """Both joints of the finger that ``joint`` belongs to (the palms stand alone)."""
    spec = JOINTS[joint_index(joint)]
    if spec.kind.value == "palm":
        return [spec.index]
    finger = spec.name.split("_")[0]
    return [joint_index(f"{finger}_proximal"), joint_index(f"{finger}_distal")]


def sweep(model: HandModel, pressures_pa: np.ndarray, chambers: list[int] | None = None) -> Sweep:
    """Equilibria with the given chambers (default: all 12) at each pressure, the others vented."""
    selected = list(range(NUM_JOINTS)) if chambers is None else chambers
    pressure = np.zeros((len(pressures_pa), NUM_JOINTS))
    pressure[:, selected] = np.asarray(pressures_pa, dtype=np.float64)[:, None]
    solution = model.equilibrium(pressure)
    return Sweep(pressure, solution.angle_rad, solution.saturated)


def loading_loop(
    model: HandModel, hysteresis: PlayHysteresis, chambers: list[int], peak_pa: float, points: int = 141
) -> Sweep:
    """Load the chambers from 0 to ``peak_pa`` and unload them back to 0 through the hysteresis."""
    up = np.linspace(0.0, peak_pa, points)
    path = np.concatenate([up, up[-2::-1]])
    pressure = np.zeros((len(path), NUM_JOINTS))
    pressure[:, chambers] = path[:, None]
    hysteresis.reset(np.zeros(NUM_JOINTS))
    effective = np.array([hysteresis.update(row) for row in pressure])
    solution = model.equilibrium(effective)
    return Sweep(pressure, solution.angle_rad, solution.saturated)
