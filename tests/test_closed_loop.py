"""The gesture closed loop and a move's answer, in simulated time, without ROS.

The plant is one seeded print with twice the default manufacturing spread (the simulator's own
actuator tables, another seed than the simulator's default), behind first-order pressure and
joint lags: what the loop must correct is the print's difference from the nominal model.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from osor_gestures.closed_loop import ClosedLoopSettings
from osor_gestures.library import Gesture, load_gesture_library
from osor_gestures.motion import GestureMove, MoveOutcome, SettleSettings, move_status
from osor_gestures.planner import plan_gesture, with_joints_vented
from osor_msgs_py.layout import JOINT_NAMES, joint_index
from osor_sim.objects import SceneObject
from osor_sim.plant import build_plant
from osor_sim.settings import ManufacturingSpread, SimSettings

from .test_contact import BALL, MIDDLE

LIMITS_PA = (-50e3, 140e3)
PERIOD_S = 0.02  # the gesture node's default command rate, 50 Hz
PRESSURE_LAG_S = 0.15
CLOSED_LOOP = ClosedLoopSettings()
JOINT_LAG_S = 0.05


class LaggedPrint:
    """Chamber pressures follow the command with a lag, joints follow the print's quasi-static angles."""

    def __init__(self, seed: int, kinematics, objects: tuple[SceneObject, ...] = ()) -> None:
        spread = ManufacturingSpread(modulus_relative_std=0.06, rest_angle_std_rad=float(np.deg2rad(2.0)))
        plant = build_plant(dataclasses.replace(SimSettings(), seed=seed, spread=spread, objects=objects), kinematics)
        self._actuators, self._contact = plant.actuators, plant.contact  # the simulator's objects, if any
        self.pressure_pa = np.zeros(12)
        self.angle_rad = self._actuators.angles(self.pressure_pa)[0]
        self.velocity_rad_s = np.zeros(12)

    def step(self, command_pa: np.ndarray, dt_s: float) -> None:
        self.pressure_pa += (command_pa - self.pressure_pa) * (1.0 - np.exp(-dt_s / PRESSURE_LAG_S))
        free = self._actuators.angles(self.pressure_pa)[0]
        new = self.angle_rad + (free - self.angle_rad) * (1.0 - np.exp(-dt_s / JOINT_LAG_S))
        if self._contact is not None:
            new = self._contact.resolve(self.angle_rad, new)
        self.velocity_rad_s = (new - self.angle_rad) / dt_s
        self.angle_rad = new


def run_move(plant: LaggedPrint, move: GestureMove, seconds: float, measured=lambda a: a) -> MoveOutcome | None:
    time_s = move.ramping_until_s - 0.6
    command = move.step(time_s, None, None, None)
    for _ in range(int(seconds / PERIOD_S)):
        plant.step(command, PERIOD_S)
        time_s += PERIOD_S
        command = move.step(time_s, measured(plant.angle_rad.copy()), plant.velocity_rad_s, plant.pressure_pa)
    return move.outcome


def new_move(plan, closed_loop: ClosedLoopSettings | None = CLOSED_LOOP) -> GestureMove:
    return GestureMove(
        plan, np.zeros(12), 0.0, duration_s=0.6, limits_pa=LIMITS_PA, closed_loop=closed_loop, settle=SettleSettings()
    )


@pytest.fixture(scope="module")
def library():
    return load_gesture_library()


@pytest.fixture(scope="module")
def plant_factory(kinematics):
    return lambda seed=31, objects=(): LaggedPrint(seed, kinematics, objects)


@pytest.mark.parametrize("name", ["fist", "number_1", "number_7"])
def test_closed_loop_reaches_what_the_open_loop_misses(plant_factory, library, hand_model, name):
    plan = plan_gesture(library[name], hand_model)
    errors = {}
    for mode, settings in (("open", None), ("closed", ClosedLoopSettings())):
        plant = plant_factory()
        outcome = run_move(plant, new_move(plan, closed_loop=settings), 4.0)
        assert outcome is not None
        errors[mode] = np.abs(plant.angle_rad - plan.target_rad)[plan.active]
    assert np.rad2deg(errors["closed"].max()) < 1.5, np.rad2deg(errors["closed"])
    assert errors["closed"].max() < 0.5 * errors["open"].max()


def test_the_answer_says_reached_with_the_worst_joint(plant_factory, library, hand_model):
    plan = plan_gesture(library["fist"], hand_model)
    outcome = run_move(plant_factory(), new_move(plan), 4.0)
    assert outcome.reached and outcome.worst_joint in JOINT_NAMES
    assert outcome.worst_error_rad <= SettleSettings().tolerance_rad
    assert outcome.summary().startswith("fist: reached in ")


def test_a_target_beyond_reach_times_out_at_the_limit_without_winding_up(plant_factory, hand_model):
    target = np.full(12, np.nan)
    target[joint_index("index_distal")] = np.deg2rad(104.0)  # at the nominal reach: beyond this print's
    plan = plan_gesture(Gesture("far", "", target), hand_model)
    move = new_move(plan)
    outcome = run_move(plant_factory(), move, 6.0)
    assert outcome is not None and not outcome.reached
    assert "index_distal" in outcome.saturated and "at a pressure limit: index_distal" in outcome.summary()
    # Anti-windup: the offset stopped growing once the chamber hit the limit.
    assert np.rad2deg(abs(move._trim.offset_rad[joint_index("index_distal")])) < 10.0


def test_a_joint_without_measurement_stays_open_loop_and_is_not_called_reached(plant_factory, library, hand_model):
    plan = plan_gesture(library["number_1"], hand_model)
    lost = joint_index("middle_distal")

    def without_imu(angle_rad):
        angle_rad[lost] = np.nan
        return angle_rad

    move = new_move(plan)
    outcome = run_move(plant_factory(), move, 4.0, measured=without_imu)
    assert outcome is not None and not outcome.reached
    assert "middle_distal" in outcome.unmeasured
    assert move._trim.offset_rad[lost] == 0.0
    np.testing.assert_allclose(
        move.step(10.0, np.full(12, np.nan), np.zeros(12), np.zeros(12))[lost], plan.pressure_pa[lost]
    )


def test_a_finger_closing_on_a_ball_is_held_instead_of_pressed_harder_and_answers_grasped(
    plant_factory, library, hand_model
):
    """The ball scene's gesture on the simulator's contact: the middle finger alone closes (the
    others vented, as the scene asks), stops on the ball, is detected as held, and the answer is a
    success that says so; the held trim does not press harder."""
    others = tuple(j for j in range(12) if j not in MIDDLE)
    plan = with_joints_vented(plan_gesture(library["fist"], hand_model), others)
    assert not plan.active[list(others)].any() and (plan.pressure_pa[list(others)] == 0.0).all()
    plant = plant_factory(objects=(BALL,))
    move = new_move(plan)
    outcome = run_move(plant, move, 4.0)
    assert outcome is not None and outcome.reached
    assert "middle_proximal" in outcome.held
    assert outcome.summary().startswith("fist: grasped in ")
    assert np.rad2deg(plan.target_rad[MIDDLE[0]] - plant.angle_rad[MIDDLE[0]]) > 3.0  # the ball is in the way
    status = move_status(move)
    assert status.ok and status.state == "grasped" and "middle_proximal" in status.held
    pressure_when_held = move._trim.pressures()[MIDDLE[0]]
    run_move(plant, move, 2.0)
    assert move._trim.pressures()[MIDDLE[0]] <= pressure_when_held + 1.0


@pytest.mark.parametrize(("gap_from_s", "gap_s"), [(0.5, 0.3), (0.5, 0.5), (0.6, 0.3)])
def test_a_node_that_skips_steps_as_the_finger_reaches_the_ball_still_finds_it_held(
    plant_factory, library, hand_model, gap_from_s, gap_s
):
    """The gesture node short of CPU: no step while the finger reaches the ball and its pressures
    rise to their limit. The rise it stood still through, before the gap, still counts."""
    others = tuple(j for j in range(12) if j not in MIDDLE)
    plan = with_joints_vented(plan_gesture(library["fist"], hand_model), others)
    plant, move = plant_factory(objects=(BALL,)), new_move(plan)
    start_s = time_s = move.ramping_until_s - 0.6
    command = move.step(time_s, None, None, None)
    while time_s - start_s < 4.0:
        plant.step(command, PERIOD_S)
        time_s += PERIOD_S
        if not gap_from_s <= time_s - start_s < gap_from_s + gap_s:
            command = move.step(time_s, plant.angle_rad.copy(), plant.velocity_rad_s, plant.pressure_pa)
    assert move.outcome is not None and move.outcome.summary().startswith("fist: grasped in "), move.outcome
    assert set(move.outcome.held) == {"middle_proximal", "middle_distal"}


def test_the_status_says_what_a_move_does_and_warns_only_when_it_missed(plant_factory, library, hand_model):
    assert move_status(None).state == "idle"
    plan = plan_gesture(library["fist"], hand_model)
    move = new_move(plan)
    assert move_status(move).state == "moving" and move_status(move).ok
    run_move(plant_factory(), move, 4.0)
    assert move_status(move).state == "reached"
    target = np.full(12, np.nan)
    target[joint_index("index_proximal")] = np.deg2rad(120.0)  # beyond its reach
    missed = new_move(plan_gesture(Gesture("far", "test", target), hand_model))
    run_move(plant_factory(), missed, 5.0)
    assert move_status(missed).state == "not reached" and not move_status(missed).ok


def test_no_measurement_at_all_times_out_honestly(library, hand_model):
    plan = plan_gesture(library["fist"], hand_model)
    move = new_move(plan)
    for step in range(300):
        move.step(step * PERIOD_S, None, None, None)
    assert move.outcome is not None and not move.outcome.reached
    assert "no joint angle measured" in move.outcome.summary()


def test_a_short_measurement_gap_keeps_the_trim_a_long_one_drops_it(plant_factory, library, hand_model):
    plan = plan_gesture(library["fist"], hand_model)
    plant, move = plant_factory(), new_move(plan)
    run_move(plant, move, 3.0)
    joint = joint_index("middle_distal")
    trimmed = move._trim.offset_rad[joint]
    assert abs(trimmed) > np.deg2rad(0.5)  # the print needed a trim there
    time_s = move._trim._last_time_s
    gap = plant.angle_rad.copy()
    gap[joint] = np.nan
    for _ in range(10):  # 0.2 s without the joint
        time_s += PERIOD_S
        move.step(time_s, gap, plant.velocity_rad_s, plant.pressure_pa)
    assert move._trim.offset_rad[joint] == trimmed
    for _ in range(30):  # 0.6 s more: open loop
        time_s += PERIOD_S
        move.step(time_s, gap, plant.velocity_rad_s, plant.pressure_pa)
    assert move._trim.offset_rad[joint] == 0.0


def test_a_reached_gesture_holds_still_pressures_through_the_estimate_s_noise(plant_factory, library, hand_model):
    """Within the deadband the trim rests: the held gesture's commands stop changing, so the
    controller can go idle, though the estimate keeps jittering by a few tenths of a degree."""
    plan = plan_gesture(library["fist"], hand_model)
    plant, move = plant_factory(), new_move(plan)
    rng = np.random.default_rng(5)
    noisy = lambda angle: angle + rng.normal(0.0, np.deg2rad(0.1), angle.shape)  # noqa: E731
    outcome = run_move(plant, move, 4.0, noisy)
    assert outcome is not None and outcome.reached
    time_s, commands = move._trim._last_time_s, []
    for _ in range(100):
        time_s += PERIOD_S
        plant.step(commands[-1] if commands else move._trim.pressures(), PERIOD_S)
        commands.append(move.step(time_s, noisy(plant.angle_rad.copy()), plant.velocity_rad_s, plant.pressure_pa))
    assert np.ptp(np.array(commands), axis=0).max() < 1.0  # Pa, over two seconds


def test_the_hold_stays_still_at_the_idle_rate_and_wakes_when_a_joint_is_moved(plant_factory, library, hand_model):
    """At the controller's idle rate each joint angle rests on fewer measurements: the estimate
    comes five times less often, jitters more and sits a little apart from the full-rate one. A
    held gesture keeps still pressures through that (else every trim step would bring the full rate
    back), yet a joint that is really moved off its target wakes the trim."""
    plan = plan_gesture(library["fist"], hand_model)
    plant, move = plant_factory(), new_move(plan)
    rng = np.random.default_rng(8)
    outcome = run_move(plant, move, 4.0, lambda angle: angle + rng.normal(0.0, np.deg2rad(0.05), angle.shape))
    assert outcome is not None and outcome.reached
    time_s, commands, measured = move._trim._last_time_s, [], None
    shift_rad = np.deg2rad(0.15)  # the idle estimate's offset from the full-rate one
    for period in range(1000):  # 20 s, a joint state every fifth command: 10 Hz
        time_s += PERIOD_S
        plant.step(commands[-1] if commands else move._trim.pressures(), PERIOD_S)
        if period % 5 == 0:
            measured = plant.angle_rad + shift_rad + rng.normal(0.0, np.deg2rad(0.2), 12)
        commands.append(move.step(time_s, measured.copy(), plant.velocity_rad_s, plant.pressure_pa))
    assert np.ptp(np.array(commands), axis=0).max() < 1.0  # Pa, over twenty seconds
    pushed = joint_index("index_proximal")
    for _ in range(25):  # 0.5 s with that joint 3 degrees short of its target
        time_s += PERIOD_S
        plant.step(commands[-1], PERIOD_S)
        measured = plant.angle_rad.copy()
        measured[pushed] -= np.deg2rad(3.0)
        commands.append(move.step(time_s, measured, plant.velocity_rad_s, plant.pressure_pa))
    assert np.abs(commands[-1] - commands[-26]).max() > 100.0
