"""Each IMU fault the simulated hand injects, against the driver in simulated time: what /diagnostics
says, how soon, and the worst error of any joint angle published as a measurement (the target:
nothing beyond 3 deg; unknown joints are published as NaN and are not counted).

The hand moves through random pressures the whole time (a command every 0.4 s); each fault starts
at 1 s and lasts to the end (8 s); every published sample is compared with the simulated hand's
true angles at the sample's own time. Seeds 1-3 of the simulated hand. Prints a Markdown table for
docs/BENCHMARKS.md.

    .venv/bin/python bench/bench_imu_faults.py
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.simhand import SimulatedHand

from osor_driver.diagnostics import imu_report
from osor_kinematics import load_hand_kinematics
from osor_msgs_py.layout import IMU_NAMES
from osor_sim.settings import load_sim_settings

FAULT_AT_S = 1.0
RUN_S = 8.0
SEEDS = (1, 2, 3)
FAULTS = {
    "none (healthy hand)": {},
    "stops (samples flagged invalid): middle_proximal": {"imu_stop": IMU_NAMES.index("middle_proximal")},
    "sends garbage flagged valid: middle_distal": {"imu_garbage": IMU_NAMES.index("middle_distal")},
    "freezes (repeats its last sample, flagged valid): thumb_proximal": {
        "imu_frozen": IMU_NAMES.index("thumb_proximal")
    },
    "stops: palm_base (parent of four joints)": {"imu_stop": IMU_NAMES.index("palm_base")},
}


def run(fault: dict, seed: int) -> dict:
    settings = dataclasses.replace(load_sim_settings(), seed=seed)
    hand = SimulatedHand(settings, load_hand_kinematics(), output_every=5, imu_fault_at_s=FAULT_AT_S, **fault)
    rng = np.random.default_rng(seed)
    first_report: float | None = None
    message = ""
    while hand.now_s < RUN_S:
        hand.command(rng.uniform(-40e3, 130e3, 12))
        step_end = hand.now_s + 0.4
        while hand.now_s < step_end:
            hand.run(0.005)
            report = imu_report(hand.core)
            if fault and hand.now_s > FAULT_AT_S and report.level.name == "ERROR":
                first_report = first_report if first_report is not None else hand.now_s - FAULT_AT_S
                message = report.message
            elif not fault:
                message = report.message
    samples = [sample for sample in hand.samples if sample.device_time_s > 0.2]  # after the first lock
    angle = np.array([sample.angle_rad for sample in samples])
    error = np.abs(angle - hand.true_angles_rad(np.array([sample.device_time_s for sample in samples])))
    valid = np.isfinite(angle)
    worst = float(np.rad2deg(error[valid].max())) if valid.any() else 0.0
    return {"worst_deg": worst, "detected_s": first_report, "message": message, "unknown": int((~valid).sum())}


def main() -> None:
    started = time.perf_counter()
    print(
        f"Measured {time.strftime('%Y-%m-%d')}: the driver core in simulated time, seeds {SEEDS}, the hand moving "
        f"through random pressures, the fault from {FAULT_AT_S:.0f} s to {RUN_S:.0f} s.\n"
    )
    print(
        "| fault | /diagnostics `imus` (level ERROR) | reported after | worst error published as valid "
        "| unknown joint-samples (NaN) |"
    )
    print("|---|---|---:|---:|---:|")
    for name, fault in FAULTS.items():
        results = [run(fault, seed) for seed in SEEDS]
        worst = max(r["worst_deg"] for r in results)
        detected = [r["detected_s"] for r in results]
        after = "—" if not fault else ("never" if None in detected else f"{max(detected) * 1e3:.0f} ms")
        unknown = sum(r["unknown"] for r in results)
        print(f"| {name} | {results[0]['message']} | {after} | {worst:.2f}° | {unknown} |", flush=True)
    print(f"\n({time.perf_counter() - started:.0f} s)")


if __name__ == "__main__":
    main()
