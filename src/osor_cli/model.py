"""``osor model``: the AOB model's forward curves and inverse values, as a table, JSON or PNG.

osor model                                  every joint, all chambers at -50..140 kPa
osor model --joint index_distal             one chamber alone (its finger's joints shown)
osor model --joint index_distal --angles 60,90   pressures that hold those angles
osor model --plot curves.png                the paper's Fig. 7(d)/(e) and 8(b) in the model
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from osor_actuator import HandModel, load_hand_model, load_hysteresis
from osor_actuator.curves import chambers_of, finger_of, sweep
from osor_config import ConfigError
from osor_msgs_py.layout import DEFAULT_MAX_PRESSURE_PA, DEFAULT_MIN_PRESSURE_PA, JOINT_NAMES, joint_index

from .outputs import unwritable


def parse_range_kpa(text: str) -> np.ndarray:
    """'LOW:HIGH:STEP' in kPa -> pressures in Pa (inclusive of HIGH when it falls on a step)."""
    try:
        low, high, step = (float(part) for part in text.split(":"))
    except ValueError:
        raise ConfigError(f"--pressures {text!r}: expected LOW:HIGH:STEP in kPa, e.g. -50:140:10") from None
    if not (step > 0 and high >= low):
        raise ConfigError(f"--pressures {text!r}: needs STEP > 0 and HIGH >= LOW")
    return np.arange(low, high + step / 2, step) * 1e3


def forward_rows(model: HandModel, pressures_pa: np.ndarray, joint: str | None) -> dict:
    chambers = None if joint is None else chambers_of(joint)
    shown = list(range(12)) if joint is None else finger_of(joint)
    result = sweep(model, pressures_pa, chambers)
    return {
        "pressurised": "all chambers" if joint is None else joint,
        "joints": [JOINT_NAMES[i] for i in shown],
        "rows": [
            {
                "pressure_kpa": round(float(p) / 1e3, 6),
                "angle_deg": [round(float(np.rad2deg(a)), 4) for a in angles[shown]],
                "saturated": [bool(s) for s in saturated[shown]],
            }
            for p, angles, saturated in zip(pressures_pa, result.angle_rad, result.saturated, strict=True)
        ],
    }


def inverse_rows(model: HandModel, joint: str, angles_deg: list[float]) -> dict:
    """Pressures that hold ``joint`` at each angle; each flagged where it lies beyond the pressure
    limits (then the hand cannot hold that angle: a command would be clamped)."""
    index = joint_index(joint)
    shown = finger_of(joint)
    rows = []
    for angle in angles_deg:
        target = model.rest_angle_rad.copy()
        target[index] = np.deg2rad(angle)
        pressure = model.pressures_for(target)
        within = [bool(DEFAULT_MIN_PRESSURE_PA <= pressure[i] <= DEFAULT_MAX_PRESSURE_PA) for i in shown]
        rows.append(
            {
                "angle_deg": angle,
                "pressure_kpa": [float(round(pressure[i] / 1e3, 4)) for i in shown],
                "within_limits": within,
            }
        )
    return {
        "joint": joint,
        "others_at_rest": True,
        "limits_kpa": [DEFAULT_MIN_PRESSURE_PA / 1e3, DEFAULT_MAX_PRESSURE_PA / 1e3],
        "chambers": [JOINT_NAMES[i] for i in shown],
        "rows": rows,
    }


def _format_forward(data: dict) -> str:
    width = max(len(name) for name in data["joints"]) + 1
    lines = [f"pressurised: {data['pressurised']}; angles in deg (* = beyond the model's bracket)"]
    lines.append(f"{'p kPa':>8} " + " ".join(f"{name:>{width}}" for name in data["joints"]))
    for row in data["rows"]:
        cells = [
            f"{a:{width - 1}.2f}{'*' if s else ' '}" for a, s in zip(row["angle_deg"], row["saturated"], strict=True)
        ]
        lines.append(f"{row['pressure_kpa']:8.1f} " + " ".join(cells))
    return "\n".join(lines)


def _format_inverse(data: dict) -> str:
    low, high = data["limits_kpa"]
    lines = [f"pressures (kPa) that hold {data['joint']} at each angle, every other joint at rest"]
    lines.append(f"{'angle deg':>10} " + " ".join(f"{name:>17}" for name in data["chambers"]))
    for row in data["rows"]:
        cells = [
            f"{p:16.3f}{' ' if ok else '*'}" for p, ok in zip(row["pressure_kpa"], row["within_limits"], strict=True)
        ]
        lines.append(f"{row['angle_deg']:10.2f} " + " ".join(cells))
    if not all(all(row["within_limits"]) for row in data["rows"]):
        lines.append(f"* beyond the pressure limits ({low:.0f}..{high:.0f} kPa): the hand cannot hold that angle")
    return "\n".join(lines)


def run_model(joint: str | None, pressures: str, angles: str | None, as_json: bool, plot: Path | None) -> int:
    if joint is not None and joint not in JOINT_NAMES:
        print(f"osor model: unknown joint {joint!r}; valid: {', '.join(JOINT_NAMES)}", file=sys.stderr)
        return 2
    if plot is not None and (problem := unwritable(plot)):
        print(f"osor model: cannot write {plot}: {problem}", file=sys.stderr)
        return 1
    model = load_hand_model()
    if plot is not None:
        from .model_plot import plot_curves

        plot_curves(model, load_hysteresis(), plot)
        print(f"wrote {plot}")
        return 0
    if angles is not None:
        if joint is None:
            print("osor model: --angles needs --joint", file=sys.stderr)
            return 2
        try:
            values = [float(a) for a in angles.split(",")]
        except ValueError:
            print(f"osor model: --angles {angles!r}: expected degrees separated by commas", file=sys.stderr)
            return 2
        data = inverse_rows(model, joint, values)
        print(json.dumps(data, indent=2) if as_json else _format_inverse(data))
        return 0
    data = forward_rows(model, parse_range_kpa(pressures), joint)
    print(json.dumps(data, indent=2) if as_json else _format_forward(data))
    return 0
