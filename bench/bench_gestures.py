"""Gestures on simulated prints, closed loop against open loop, and what planning costs.

Each print is one seeded simulated hand (the project's simulator: pneumatics, actuators, IMUs) with
twice the default manufacturing spread, on seeds the tests and the tuning never used; the driver's
core estimates the joint angles from its IMUs and the gesture's move (osor_gestures.motion) runs at
the gesture node's 50 Hz on them, everything in simulated time. Every gesture of the library is
reached from the previous one, in library order, and held ``--hold`` seconds: the error is the
published (estimated) angle against the target at the end, over the gesture's targeted joints; the
settle time is the move's answer. References in the same run: the open loop (the model's plan
alone) on the same prints, planned from the nominal model and from the model ``osor calibrate
--actuators`` fits to each print (its sweep run on the print in simulated time, the fitted
parameters compared with the print's own); for planning, one call of the model's inverse.

With ``--pressure-floor``, only the time the chambers alone take to reach an opening gesture's
plan, commanded as a step (the floor under any settle time).

    .venv/bin/python bench/bench_gestures.py [--seeds 41 42 43] [--hold 3.5] [--planning-only | --pressure-floor]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.simhand import SimulatedHand, follow_move, run_sweep

from osor_actuator import load_hand_model, load_hysteresis
from osor_actuator.calibration import calibration_of
from osor_actuator.fit import fit_actuators
from osor_actuator.slopes import TabulatedInverse
from osor_actuator.sweep import ActuatorSweep
from osor_config.table_cache import CACHE_DIR_ENV
from osor_gestures.closed_loop import ClosedLoopSettings
from osor_gestures.library import load_gesture_library
from osor_gestures.motion import GestureMove, SettleSettings
from osor_gestures.planner import plan_gesture
from osor_kinematics import load_hand_kinematics
from osor_msgs_py.layout import FINGERS
from osor_sim.settings import ManufacturingSpread, load_sim_settings
from timing import per_call_us

PERIOD_S = 0.02
TRANSITION_S = 0.6
LIMITS_PA = (-50e3, 140e3)


def print_hand(seed: int, kinematics) -> SimulatedHand:
    """One print: the simulated hand of ``seed`` with twice the default spread."""
    base = load_sim_settings()
    spread = ManufacturingSpread(
        modulus_relative_std=2 * base.spread.modulus_relative_std,
        rest_angle_std_rad=2 * base.spread.rest_angle_std_rad,
    )
    settings = dataclasses.replace(base, seed=seed, ticks_per_wake=4, spread=spread)
    return SimulatedHand(settings, kinematics, output_every=5)


def calibrate_print(seed: int, kinematics):
    """``osor calibrate --actuators`` on the print, in simulated time: the fitted model and the fit."""
    hand = print_hand(seed, kinematics)
    hand.run(1.0)
    fit = fit_actuators(*run_sweep(hand, ActuatorSweep()))
    truth = hand.plant.actuators.model
    return load_hand_model(calibration=fit.calibration), fit, truth


def run_print(seed: int, closed: bool, hold_s: float, *, library, model, kinematics, calibration=None) -> dict:
    """{gesture: (RMS error deg, worst error deg, settle time s or None, pads apart mm or None)} on
    one print, the last for the oppositions: the thumb's pad to the nearest fingertip pad at the
    measured angles. The moves compensate the hysteresis of the print ``calibration`` describes
    (the nominal one without)."""
    hysteresis = load_hysteresis(calibration=calibration)
    hand = print_hand(seed, kinematics)
    hand.run(1.0)
    command = np.zeros(12)
    results = {}
    for name, gesture in library.gestures.items():
        plan = plan_gesture(gesture, model)
        move = GestureMove(
            plan,
            command,
            hand.now_s,
            duration_s=TRANSITION_S,
            limits_pa=LIMITS_PA,
            closed_loop=ClosedLoopSettings() if closed else None,
            settle=SettleSettings(),
            hysteresis=hysteresis,
        )
        end_s = hand.now_s + hold_s
        while hand.now_s < end_s:
            command = follow_move(hand, move, hysteresis, PERIOD_S)
        error = np.rad2deg(hand.samples[-1].angle_rad - plan.target_rad)[plan.active]
        outcome = move.outcome
        settle = outcome.elapsed_s if outcome is not None and outcome.reached else None
        apart_mm = None
        if gesture.kind == "opposition":
            pads = kinematics.fingertip_pads(hand.samples[-1].angle_rad)[0]
            thumb = FINGERS.index("thumb")
            apart_mm = float(np.linalg.norm(np.delete(pads, thumb, axis=0) - pads[thumb], axis=1).min() * 1e3)
        if error.size:
            rms, worst = float(np.sqrt(np.nanmean(error**2))), float(np.nanmax(np.abs(error)))
            results[name] = (rms, worst, settle, apart_mm)
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[41, 42, 43])
    parser.add_argument("--hold", type=float, default=3.5, help="seconds per gesture (default 3.5)")
    parser.add_argument("--planning-only", action="store_true", help="skip the simulated prints")
    parser.add_argument("--pressure-floor", action="store_true", help="only the chambers' own opening times")
    args = parser.parse_args()
    model, kinematics = load_hand_model(), load_hand_kinematics()
    library = load_gesture_library(model=model, kinematics=kinematics)
    if args.planning_only:
        print_planning(library, model, kinematics)
        return
    if args.pressure_floor:
        print_pressure_floor(args.seeds, library, model, kinematics)
        return
    runs = {
        (seed, closed): run_print(seed, closed, args.hold, library=library, model=model, kinematics=kinematics)
        for seed in args.seeds
        for closed in (True, False)
    }
    calibrations = {seed: calibrate_print(seed, kinematics) for seed in args.seeds}
    for seed, (calibrated, fit, _) in calibrations.items():
        runs[(seed, "calibrated")] = run_print(
            seed, False, args.hold, library=library, model=calibrated, kinematics=kinematics,
            calibration=fit.calibration,
        )  # fmt: skip
    modes = (True, False, "calibrated")
    git = ["git", "rev-parse", "--short", "HEAD"]
    commit = subprocess.run(git, check=False, capture_output=True, text=True).stdout.strip()
    machine = f"{platform.machine()}, Python {platform.python_version()}"
    print(f"Measured {time.strftime('%Y-%m-%d')} at commit {commit} on {machine};")
    print(f"prints (seeds) {', '.join(map(str, args.seeds))}, spread twice the default, {args.hold} s per gesture.\n")
    print(
        "| gesture | closed loop: RMS / worst (deg) | settled in (s) | open loop: RMS / worst (deg) "
        "| open loop, calibrated print |"
    )
    print("|---|---:|---:|---:|---:|")
    all_closed, all_open, all_calibrated, worst_gesture = [], [], [], 0.0
    for name in runs[(args.seeds[0], True)]:
        closed, opened, calibrated = ([runs[(seed, mode)][name] for seed in args.seeds] for mode in modes)
        rms_c, rms_o, rms_k = (float(np.sqrt(np.mean([r[0] ** 2 for r in rs]))) for rs in (closed, opened, calibrated))
        all_closed.append(rms_c)
        all_open.append(rms_o)
        all_calibrated.append(rms_k)
        worst_gesture = max(worst_gesture, rms_c)
        settles = [r[2] for r in closed]
        settle = "not settled" if any(s is None for s in settles) else f"{max(settles):.2f}"
        print(
            f"| {name} | {rms_c:.2f} / {max(r[1] for r in closed):.2f} | {settle} | "
            f"{rms_o:.2f} / {max(r[1] for r in opened):.2f} | {rms_k:.2f} / {max(r[1] for r in calibrated):.2f} |"
        )
    print(
        f"\nOver all gestures: closed loop {np.sqrt(np.mean(np.square(all_closed))):.2f} deg RMS (worst gesture "
        f"{worst_gesture:.2f}), open loop {np.sqrt(np.mean(np.square(all_open))):.2f} deg RMS, open loop after "
        f"the calibration {np.sqrt(np.mean(np.square(all_calibrated))):.2f} deg RMS.\n"
    )
    print("| opposition | closed loop: thumb pad to the nearest fingertip pad at the measured angles (mm) |")
    print("|---|---:|")
    for name, result in runs[(args.seeds[0], True)].items():
        if result[3] is not None:
            print(f"| {name} | {max(runs[(seed, True)][name][3] for seed in args.seeds):.1f} |")
    print()
    print_calibrations(calibrations)
    print_planning(library, model, kinematics)


def print_calibrations(calibrations: dict) -> None:
    """How close each print's fitted parameters came to the print's own."""
    print("| print (seed) | rest angle: worst error (deg) | stiffness factor: worst error | fitted model RMS (deg) |")
    print("|---:|---:|---:|---:|")
    nominal = load_hand_model()
    for seed, (_, fit, truth) in calibrations.items():
        own = calibration_of(truth, nominal)
        rest_error = np.rad2deg(np.abs(fit.calibration.rest_angle_rad - truth.rest_angle_rad)).max()
        stiffness_error = np.abs(fit.calibration.stiffness_factor - own.stiffness_factor).max()
        rms = np.rad2deg(np.sqrt(np.mean(fit.fitted_rms_rad**2)))
        print(f"| {seed} | {rest_error:.2f} | {stiffness_error:.3f} | {rms:.2f} |")
    print()


def print_pressure_floor(seeds: list[int], library, model, kinematics) -> None:
    """How long the chambers alone take to reach an opening gesture's plan from ``fist``, the plan
    commanded as a step: with the valves' bang-bang regulation nothing reaches it sooner."""
    print("| from fist to | print (seed) | every chamber within 2 kPa of the plan after (s) |")
    print("|---|---:|---:|")
    for seed in seeds:
        hand = print_hand(seed, kinematics)
        for goal in ("open", "number_5"):
            hand.command(plan_gesture(library["fist"], model).pressure_pa)
            hand.run(3.0)
            target = plan_gesture(library[goal], model).pressure_pa
            start_s = hand.now_s
            hand.command(target)
            while np.abs(hand.plant.pressure_pa - target).max() > 2e3 and hand.now_s - start_s < 10.0:
                hand.run(0.01)
            hand.samples.clear()
            print(f"| {goal} | {seed} | {hand.now_s - start_s:.2f} |")
    print()


def print_planning(library, model, kinematics) -> None:
    """Planning one gesture (as the node does, from the tabulated inverse) against one call of the
    exact inverse; loading the library with its oppositions solved, and read from the table cache."""
    fist = library["fist"]
    inverse = TabulatedInverse(model)  # what the gesture node plans with
    plan_us = per_call_us(lambda: plan_gesture(fist, inverse), 50)
    inverse_us = per_call_us(lambda: model.pressures_for(fist.resolved_targets(model.rest_angle_rad)), 50)
    before = os.environ.get(CACHE_DIR_ENV)
    with tempfile.TemporaryDirectory() as cache:
        os.environ[CACHE_DIR_ENV] = cache
        solved_s = seconds(lambda: load_gesture_library(model=model, kinematics=kinematics))  # fills the cache
        cached_s = seconds(lambda: load_gesture_library(model=model, kinematics=kinematics))
    if before is None:
        del os.environ[CACHE_DIR_ENV]
    else:
        os.environ[CACHE_DIR_ENV] = before
    print(
        "| planning a gesture | one call of the exact inverse (reference) | ratio "
        "| loading the library: solved / cached |"
    )
    print("|---:|---:|---:|---:|")
    print(
        f"| {plan_us / 1e3:.2f} ms | {inverse_us / 1e3:.2f} ms | {plan_us / inverse_us:.1f}× "
        f"| {solved_s:.2f} s / {cached_s * 1e3:.0f} ms |"
    )


def seconds(run) -> float:
    start = time.perf_counter()
    run()
    return time.perf_counter() - start


if __name__ == "__main__":
    main()
