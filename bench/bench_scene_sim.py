"""Cost of the simulated hand and the driver's core per simulated second, against what is active.

In simulated time (``tests/simhand.py``: the firmware, the driver's runner and core, no ROS, no
pty), one process: each case runs a hand for ``--seconds`` and reports the CPU seconds per
simulated second, fastest of ``--repeats`` taken round robin over the cases. *Moving*: a new
random pressure on each active chamber every 0.4 s (in the ball scene the finger meets the ball
whenever its pressure is high); *at rest*: no command after the first second (idle telemetry at
the driver's default). The reference, measured in the same run, is the full hand moving. Then the
scaling, the full hand moving: with the first ``n`` IMUs of the joint chains fitted (the others
absent), and with only the first ``n`` chambers commanded (the others vented). Last, the held
check (``HandPlant.contacts``: whether the hand would carry each object, which the simulated hand
runs each time it comes to rest) in two ball scenes, once the scene's gesture (closed loop, as
the gesture node runs it) has pressed the finger on its ball, against the same reference. Prints Markdown.

    .venv/bin/python bench/bench_scene_sim.py [--seconds 5] [--repeats 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.simhand import SimulatedHand, follow_move

from osor_actuator import load_hand_model, load_hysteresis
from osor_config.scenes import load_scene
from osor_driver.core import DriverSettings
from osor_gestures.closed_loop import ClosedLoopSettings
from osor_gestures.library import load_gesture_library
from osor_gestures.motion import GestureMove, SettleSettings
from osor_gestures.planner import plan_gesture, with_joints_vented
from osor_kinematics import load_hand_kinematics
from osor_msgs_py.layout import IMU_NAMES, JOINT_CHILD_IMU, JOINT_PARENT_IMU, NUM_JOINTS
from osor_sim.settings import load_sim_settings

COMMAND_PERIOD_S = 0.4
GESTURE_PERIOD_S = 0.02  # the gesture node's command period


@dataclass(frozen=True)
class Case:
    """One measured hand: a scene, moving or at rest, and optionally fewer IMUs or chambers."""

    scene: str
    moving: bool
    absent: tuple[int, ...] | None = None  # absent IMUs; None: the scene's
    commanded: int | None = None  # chambers commanded, the first ones in contract order; None: the scene's

    @property
    def label(self) -> str:
        return f"{self.scene}, {'moving' if self.moving else 'at rest'}"


def cpu_per_simulated_s(case: Case, seconds: float) -> float:
    """CPU seconds per simulated second of one run (after a first simulated second, not counted)."""
    scene = load_scene(case.scene)
    absent = tuple(IMU_NAMES.index(n) for n in scene.absent_imus) if case.absent is None else case.absent
    sim = dataclasses.replace(
        load_sim_settings(scene=scene),
        imu=dataclasses.replace(load_sim_settings(scene=scene).imu, absent_imus=absent),
        ticks_per_wake=4,
    )
    hand = SimulatedHand(sim, load_hand_kinematics(), DriverSettings(absent_imus=absent), output_every=5)
    joints = np.arange(NUM_JOINTS)
    active = np.isin(joints, scene.active_joints) if case.commanded is None else joints < case.commanded
    rng = np.random.default_rng(1)
    hand.run(1.0)
    start = time.process_time()
    end_s = hand.now_s + seconds
    while hand.now_s < end_s:
        if case.moving:
            hand.command(np.where(active, rng.uniform(-40e3, 130e3, NUM_JOINTS), 0.0))
        hand.run(COMMAND_PERIOD_S)
        hand.samples.clear()
    return (time.process_time() - start) / seconds


def held_check(scene_name: str, repeats: int) -> tuple[float, bool]:
    """CPU seconds of one held check (fastest of ``repeats``) once the scene's gesture, moved to
    and held by the gesture node's closed loop, has pressed the finger on the scene's object; and
    whether the object is held."""
    scene = load_scene(scene_name)
    absent = tuple(IMU_NAMES.index(n) for n in scene.absent_imus)
    sim = dataclasses.replace(load_sim_settings(scene=scene), ticks_per_wake=4)
    hand = SimulatedHand(sim, load_hand_kinematics(), DriverSettings(absent_imus=absent), output_every=5)
    inactive = tuple(int(j) for j in np.setdiff1d(np.arange(NUM_JOINTS), scene.active_joints))
    plan = with_joints_vented(plan_gesture(load_gesture_library()[scene.gesture], load_hand_model()), inactive)
    hysteresis = load_hysteresis()
    hand.run(1.0)
    move = GestureMove(
        plan, np.zeros(NUM_JOINTS), hand.now_s, duration_s=0.5, limits_pa=(-50e3, 140e3),
        closed_loop=ClosedLoopSettings(), settle=SettleSettings(), hysteresis=hysteresis,
    )  # fmt: skip
    while move.outcome is None:
        follow_move(hand, move, hysteresis, GESTURE_PERIOD_S)
    best = np.inf
    for _ in range(repeats):
        start = time.process_time()
        contacts = hand.plant.contacts()
        best = min(best, time.process_time() - start)
    return best, bool(contacts.held[0])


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
    reference_case = Case("full", True)
    scenes = [Case(scene, moving) for moving in (True, False) for scene in ("full", "pinch", "ball")]
    fitted = {n: Case("full", True, absent=tuple(sorted(order[n:]))) for n in (9, 5, 1)}
    commanded = {n: Case("full", True, commanded=n) for n in (8, 4, 1)}
    cases = [*scenes, *fitted.values(), *commanded.values()]
    # Round robin, fastest of the repeats per case: a machine whose speed drifts during the run
    # (a shared host) slows every case alike instead of one table row.
    cost = dict.fromkeys(cases, np.inf)
    for _ in range(args.repeats):
        for case in cases:
            cost[case] = min(cost[case], cpu_per_simulated_s(case, args.seconds))
    reference = cost[reference_case]
    print("| hand | CPU s per simulated s | x full hand moving |")
    print("|---|---:|---:|")
    for case in scenes:
        print(f"| {case.label} | {cost[case]:.3f} | {cost[case] / reference:.2f} |")
    for title, rows in (("IMUs fitted", fitted), ("chambers moving", commanded)):
        print()
        print(f"| {title} (full hand moving) | CPU s per simulated s | x all |")
        print("|---:|---:|---:|")
        print(f"| all | {reference:.3f} | 1.00 |")
        for n, case in rows.items():
            print(f"| {n} | {cost[case]:.3f} | {cost[case] / reference:.2f} |")
    print()
    print("| held check, pressed finger | held | CPU ms per check | x a simulated s of the full hand moving |")
    print("|---|---|---:|---:|")
    for scene in ("ball", "ball_palm"):
        check_s, held = held_check(scene, 10 * args.repeats)
        print(f"| {scene} | {'yes' if held else 'no'} | {check_s * 1e3:.1f} | {check_s / reference:.3f} |")


if __name__ == "__main__":
    main()
