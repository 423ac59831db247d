"""Cost of the simulated hand and the driver's core per simulated second, against what is active.

In simulated time (``tests/simhand.py``: the firmware, the driver's runner and core, no ROS, no
pty), one process: each case runs a hand for ``--seconds`` and reports the CPU seconds per
simulated second, fastest of ``--repeats`` taken round robin over the cases. *Moving*: a new
random pressure on each active chamber every 0.4 s (in the ball scene the finger meets the ball
whenever its pressure is high); *at rest*: no command after the first second (idle telemetry at
the driver's default). The reference, measured in the same run, is the full hand moving. Then the
scaling with the IMUs fitted, the hand moving: the first ``n`` IMUs of a joint chain kept, the
others absent. Prints Markdown.

    .venv/bin/python bench/bench_scene_sim.py [--seconds 5] [--repeats 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.simhand import SimulatedHand

from osor_config.scenes import load_scene
from osor_driver.core import DriverSettings
from osor_kinematics import load_hand_kinematics
from osor_msgs_py.layout import IMU_NAMES, JOINT_CHILD_IMU, JOINT_PARENT_IMU, NUM_JOINTS
from osor_sim.settings import load_sim_settings

COMMAND_PERIOD_S = 0.4


def cpu_per_simulated_s(scene_name: str, moving: bool, seconds: float, absent: tuple[int, ...] | None = None) -> float:
    """CPU seconds per simulated second of one run (after a first simulated second, not counted)."""
    scene = load_scene(scene_name)
    absent = tuple(IMU_NAMES.index(n) for n in scene.absent_imus) if absent is None else absent
    sim = dataclasses.replace(
        load_sim_settings(scene=scene),
        imu=dataclasses.replace(load_sim_settings(scene=scene).imu, absent_imus=absent),
        ticks_per_wake=4,
    )
    hand = SimulatedHand(sim, load_hand_kinematics(), DriverSettings(absent_imus=absent), output_every=5)
    active = np.isin(np.arange(NUM_JOINTS), scene.active_joints)
    rng = np.random.default_rng(1)
    hand.run(1.0)
    start = time.process_time()
    end_s = hand.now_s + seconds
    while hand.now_s < end_s:
        if moving:
            hand.command(np.where(active, rng.uniform(-40e3, 130e3, NUM_JOINTS), 0.0))
        hand.run(COMMAND_PERIOD_S)
        hand.samples.clear()
    return (time.process_time() - start) / seconds


def chain_order() -> list[int]:
    """IMUs in the order a hand is built up: the palm base, then each joint's child after its parent."""
    order = [IMU_NAMES.index("palm_base")]
    while len(order) < len(IMU_NAMES):
        for joint in range(NUM_JOINTS):
            if JOINT_PARENT_IMU[joint] in order and JOINT_CHILD_IMU[joint] not in order:
                order.append(int(JOINT_CHILD_IMU[joint]))
    return order


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds measured per case")
    parser.add_argument("--repeats", type=int, default=3, help="runs per case (the fastest is kept)")
    args = parser.parse_args()
    order = chain_order()
    scenes = [(scene, moving, None) for moving in (True, False) for scene in ("full", "pinch", "ball")]
    fitted_cases = [("full", True, tuple(sorted(order[fitted:]))) for fitted in (9, 5, 1)]
    cases = scenes + fitted_cases
    # Round robin, fastest of the repeats per case: a machine whose speed drifts during the run
    # (a shared host) slows every case alike instead of one table row.
    cost = dict.fromkeys(cases, np.inf)
    for _ in range(args.repeats):
        for case in cases:
            cost[case] = min(cost[case], cpu_per_simulated_s(*case[:2], args.seconds, case[2]))
    reference = cost[("full", True, None)]
    print("| hand | CPU s per simulated s | x full hand moving |")
    print("|---|---:|---:|")
    for case in scenes:
        scene, moving, _ = case
        print(f"| {scene}, {'moving' if moving else 'at rest'} | {cost[case]:.3f} | {cost[case] / reference:.2f} |")
    print()
    print("| IMUs fitted (full hand moving) | CPU s per simulated s | x all 13 |")
    print("|---:|---:|---:|")
    print(f"| 13 | {reference:.3f} | 1.00 |")
    for fitted, case in zip((9, 5, 1), fitted_cases, strict=True):
        print(f"| {fitted} | {cost[case]:.3f} | {cost[case] / reference:.2f} |")


if __name__ == "__main__":
    main()
