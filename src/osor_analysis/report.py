"""An Analysis for people (text), for programs (JSON) and for spreadsheets (CSV).

SI inside; the outputs use the units people read a hand in, named in every key and column:
degrees, kPa, seconds, percent. NaN (not measurable: a step never reached 90 %, a bin never
visited) is ``null`` in JSON and empty in CSV.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from osor_msgs_py.layout import CHAMBER_NAMES, JOINT_NAMES

from .analysis import Analysis
from .curves import Branch
from .steps import Response


def _number(value: float, digits: int = 3) -> float | None:
    value = float(value)
    return None if not math.isfinite(value) else round(value, digits)


def _deg(value_rad: float) -> float | None:
    return _number(np.rad2deg(value_rad), 2)


def _kpa(value_pa: float) -> float | None:
    return _number(value_pa / 1e3, 2)


def _response(response: Response, *, angle: bool) -> dict:
    final_key, final = ("final_error_deg", _deg) if angle else ("final_error_kpa", _kpa)
    return {
        "rise_time_s": _number(response.rise_time_s),
        "overshoot_percent": _number(response.overshoot_percent, 1),
        "settling_time_s": _number(response.settling_time_s),
        final_key: final(response.final_error),
    }


def _branch(branch: Branch) -> list[dict]:
    return [
        {
            "pressure_kpa": _kpa(p),
            "angle_deg": _deg(a),
            "angle_std_deg": _deg(s),
            "model_angle_deg": _deg(m),
            "samples": int(n),
        }
        for p, a, s, m, n in zip(
            branch.pressure_pa,
            branch.angle_rad,
            branch.angle_std_rad,
            branch.model_angle_rad,
            branch.samples,
            strict=True,
        )
    ]


def to_json(analysis: Analysis) -> dict:
    result: dict = {
        "file": str(analysis.path),
        "counts_from": "summary section" if analysis.from_summary_section else "a scan of every record",
        "joints": [JOINT_NAMES[j] for j in analysis.joints],
        "topics": [
            {
                "topic": t.topic,
                "type": t.type_name,
                "messages": t.messages,
                "rate_hz": _number(t.rate_hz, 2),
                "median_interval_s": _number(t.median_interval_s, 5),
                "longest_interval_s": _number(t.longest_interval_s, 4),
                "longest_interval_at_s": _number(t.longest_interval_at_s, 3),
                "gaps": t.gaps,
            }
            for t in analysis.topics
        ],
        "curves": [
            {
                "joint": c.joint,
                "hysteresis_deg": _deg(c.hysteresis_rad),
                "model_rms_deg": _deg(c.model_rms_rad),
                "loading": _branch(c.loading),
                "unloading": _branch(c.unloading),
            }
            for c in analysis.curves
        ],
        "steps": [
            {
                "start_s": _number(s.start_s),
                "chamber": CHAMBER_NAMES[s.chamber],
                "from_kpa": _kpa(s.before_pa),
                "to_kpa": _kpa(s.after_pa),
                "pressure": _response(s.pressure, angle=False),
                "joint": JOINT_NAMES[s.chamber],
                "angle": _response(s.angle, angle=True) | {"final_deg": _deg(s.angle.final_value)},
            }
            for s in analysis.steps
        ],
        "tracking": [
            {
                "chamber": CHAMBER_NAMES[t.chamber],
                "samples": t.samples,
                "rms_kpa": _kpa(t.rms_pa),
                "p95_abs_kpa": _kpa(t.p95_abs_pa),
                "max_abs_kpa": _kpa(t.max_abs_pa),
                "held_samples": t.held_samples,
                "held_rms_kpa": _kpa(t.held_rms_pa),
                "held_max_abs_kpa": _kpa(t.held_max_abs_pa),
            }
            for t in analysis.tracking
        ],
        "reestimation": None,
        "read": {"messages_decoded": analysis.messages_decoded, "seconds": _number(analysis.read_seconds, 4)},
    }
    r = analysis.reestimation
    if r is not None:
        result["reestimation"] = {
            "imu_rate_hz": _number(r.imu_rate_hz, 1),
            "joint_state_rate_hz": _number(r.joint_state_rate_hz, 1),
            "frames_compared": r.frames_compared,
            "joints": [
                {"joint": JOINT_NAMES[j], "rms_deg": _deg(r.rms_rad[j]), "max_abs_deg": _deg(r.max_abs_rad[j])}
                for j in analysis.joints
            ],
        }
    return result


def _cell(value: object) -> str:
    return "" if value is None else str(value)


def _table(headers: list[str], rows: list[list[object]]) -> list[str]:
    cells = [headers] + [[_cell(v) for v in row] for row in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(headers))]
    return [
        "  ".join(c.rjust(w) if k else c.ljust(w) for k, (c, w) in enumerate(zip(row, widths, strict=True)))
        for row in cells
    ]


def to_text(analysis: Analysis) -> str:
    data = to_json(analysis)
    source = "its summary section" if data["counts_from"] == "summary section" else data["counts_from"]
    lines = [f"{data['file']} (counts from {source})"]
    if data["topics"]:
        lines += ["", "topics"]
        lines += _table(
            ["topic", "messages", "rate Hz", "median s", "longest s", "at s", "gaps"],
            [
                [
                    t["topic"],
                    t["messages"],
                    t["rate_hz"],
                    t["median_interval_s"],
                    t["longest_interval_s"],
                    t["longest_interval_at_s"],
                    t["gaps"],
                ]
                for t in data["topics"]
            ],
        )
    if data["curves"]:
        lines += ["", "pressure-angle curves (deg): loading/unloading gap, recorded minus model"]
        lines += _table(
            ["joint", "hysteresis deg", "model rms deg", "bins loading", "bins unloading"],
            [
                [c["joint"], c["hysteresis_deg"], c["model_rms_deg"], len(c["loading"]), len(c["unloading"])]
                for c in data["curves"]
            ],
        )
    if data["steps"]:
        lines += ["", f"step responses ({len(data['steps'])}; times from the setpoints' first change)"]
        lines += _table(
            [
                "t s",
                "chamber",
                "from kPa",
                "to kPa",
                "rise s",
                "overshoot %",
                "settle s",
                "error kPa",
                "angle settle s",
                "vs model deg",
            ],
            [
                [
                    s["start_s"],
                    s["chamber"],
                    s["from_kpa"],
                    s["to_kpa"],
                    s["pressure"]["rise_time_s"],
                    s["pressure"]["overshoot_percent"],
                    s["pressure"]["settling_time_s"],
                    s["pressure"]["final_error_kpa"],
                    s["angle"]["settling_time_s"],
                    s["angle"]["final_error_deg"],
                ]
                for s in data["steps"]
            ],
        )
    if data["tracking"]:
        lines += ["", "tracking: pressure minus setpoint (kPa); held = setpoint unchanged for 1 s or more"]
        lines += _table(
            ["chamber", "rms", "p95 |e|", "max |e|", "held rms", "held max |e|", "held samples"],
            [
                [
                    t["chamber"],
                    t["rms_kpa"],
                    t["p95_abs_kpa"],
                    t["max_abs_kpa"],
                    t["held_rms_kpa"],
                    t["held_max_abs_kpa"],
                    t["held_samples"],
                ]
                for t in data["tracking"]
            ],
        )
    r = data["reestimation"]
    if r is not None:
        lines += [
            "",
            f"re-estimation: offline on the IMU topics ({r['imu_rate_hz']} Hz) against the recorded angles "
            f"({r['joint_state_rate_hz']} Hz), {r['frames_compared']} frames",
        ]
        lines += _table(
            ["joint", "rms deg", "max |diff| deg"], [[j["joint"], j["rms_deg"], j["max_abs_deg"]] for j in r["joints"]]
        )
    read = data["read"]
    if read["messages_decoded"]:
        lines += ["", f"read {read['messages_decoded']} messages of the channels used in {read['seconds']} s"]
    return "\n".join(lines)


def write_csv(analysis: Analysis, folder: Path) -> list[Path]:
    """One CSV per part that has rows; returns the files written."""
    data = to_json(analysis)
    tables: dict[str, tuple[list[str], list[list[object]]]] = {}
    if data["topics"]:
        keys = list(data["topics"][0])
        tables["topics.csv"] = (keys, [[t[k] for k in keys] for t in data["topics"]])
    if data["curves"]:
        keys = ["pressure_kpa", "angle_deg", "angle_std_deg", "model_angle_deg", "samples"]
        rows = [
            [c["joint"], branch, *(b[k] for k in keys)]
            for c in data["curves"]
            for branch in ("loading", "unloading")
            for b in c[branch]
        ]
        tables["curves.csv"] = (["joint", "branch", *keys], rows)
    if data["steps"]:
        p_keys, a_keys = list(data["steps"][0]["pressure"]), list(data["steps"][0]["angle"])
        rows = [
            [
                s["start_s"],
                s["chamber"],
                s["from_kpa"],
                s["to_kpa"],
                *(s["pressure"][k] for k in p_keys),
                *(s["angle"][k] for k in a_keys),
            ]
            for s in data["steps"]
        ]
        tables["steps.csv"] = (
            [
                "start_s",
                "chamber",
                "from_kpa",
                "to_kpa",
                *(f"pressure_{k}" for k in p_keys),
                *(f"angle_{k}" for k in a_keys),
            ],
            rows,
        )
    if data["tracking"]:
        keys = list(data["tracking"][0])
        tables["tracking.csv"] = (keys, [[t[k] for k in keys] for t in data["tracking"]])
    r = analysis.reestimation
    if r is not None:
        names = [JOINT_NAMES[j] for j in analysis.joints]
        header = ["time_s", *(f"{n}_offline_deg" for n in names), *(f"{n}_recorded_deg" for n in names)]
        rows = [
            [
                round(float(t), 4),
                *np.round(np.rad2deg(a[analysis.joints]), 3),
                *np.round(np.rad2deg(rec[analysis.joints]), 3),
            ]
            for t, a, rec in zip(r.time_s, r.angle_rad, r.recorded_rad, strict=True)
        ]
        tables["reestimation.csv"] = (header, rows)
    written = []
    for name, (header, rows) in tables.items():
        path = folder / name
        with path.open("w", newline="") as stream:
            writer = csv.writer(stream)
            writer.writerow(header)
            writer.writerows(
                [[_cell(None if isinstance(v, float) and not math.isfinite(v) else v) for v in row] for row in rows]
            )
        written.append(path)
    return written
