"""The paper's single-finger ball test in simulation: each ball scene's gesture, run through the
whole pipeline (the simulated firmware and plant with contact, the driver's core and estimator, the
gesture's closed loop), closes its finger on the ball and presses it steadily for the paper's 30 s.
Held palm down, a single finger pushes the paper's 60 mm ball with nothing opposing it, so the held
check (``Contacts.held``) says it would not carry the ball, and that is never taken for a grasp; a
40 mm ball the middle finger presses against the palm is carried throughout. Hanging fingers down,
the hand opens, the 60 mm ball is put against its palm, and the middle or the index finger curls
under it (the scene's sequence): carried throughout."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from osor_actuator import load_hysteresis
from osor_config.scenes import load_scene
from osor_gestures.closed_loop import ClosedLoopSettings
from osor_gestures.library import SequenceStep, load_gesture_library
from osor_gestures.motion import GestureMove, SettleSettings
from osor_gestures.planner import plan_gesture, with_joints_vented
from osor_msgs_py.layout import IMU_NAMES, JOINT_NAMES, joint_index
from osor_sim.settings import load_sim_settings

from .simhand import SimulatedHand, follow_move

PERIOD_S = 0.02  # the gesture node's command period
HOLD_S = 30.0  # paper Sec. V: each finger held the sphere for over 30 s


@pytest.fixture(scope="module")
def library():
    return load_gesture_library()


#: Each single-finger scene: its finger, and whether its ball is carried (only where the palm
#: opposes the finger).
SCENES = {"ball": ("middle", False), "ball_thumb": ("thumb", False), "ball_index": ("index", False),
          "ball_ring": ("ring", False), "ball_pinky": ("pinky", False), "ball_palm": ("middle", True),
          "hook_ball_middle": ("middle", True), "hook_ball_index": ("index", True)}  # fmt: skip


def _move(hand: SimulatedHand, plan, hysteresis) -> GestureMove:
    return GestureMove(
        plan, hand.samples[-1].pressure_pa, hand.now_s, duration_s=0.5, limits_pa=(-50e3, 140e3),
        closed_loop=ClosedLoopSettings(), settle=SettleSettings(), hysteresis=hysteresis,
    )  # fmt: skip


@pytest.mark.parametrize("scene_name", sorted(SCENES))
def test_each_single_finger_closes_on_its_ball_and_presses_it_steadily_for_thirty_seconds(
    scene_name, library, kinematics, hand_model
):
    scene = load_scene(scene_name)
    finger, carried = SCENES[scene_name]
    finger_joints = [joint_index(f"{finger}_proximal"), joint_index(f"{finger}_distal")]
    sim = dataclasses.replace(load_sim_settings(scene=scene), ticks_per_wake=4)
    hand = SimulatedHand(sim, kinematics, output_every=5)
    hand.run(1.0)
    inactive = tuple(j for j in range(len(JOINT_NAMES)) if j not in scene.active_joints)
    hysteresis = load_hysteresis()
    sequence = library.sequences.get(scene.gesture)
    steps = sequence.steps if sequence else (SequenceStep(scene.gesture, 0.0),)
    for step in steps[:-1]:  # a sequence: each step settles and is held, as the gesture node runs it
        before = _move(hand, with_joints_vented(plan_gesture(library[step.gesture], hand_model), inactive), hysteresis)
        while before.outcome is None:
            follow_move(hand, before, hysteresis, PERIOD_S)
        for _ in range(round(step.hold_s / PERIOD_S)):
            follow_move(hand, before, hysteresis, PERIOD_S)
        assert before.outcome.reached, before.outcome
    contacts = hand.plant.contacts()
    assert contacts.placed[0], "the hand left no room for the ball"
    if len(steps) > 1:  # against the open hand's palm the ball would fall: the finger carries it
        assert not contacts.held[0]
    last = steps[-1].gesture
    move = _move(hand, with_joints_vented(plan_gesture(library[last], hand_model), inactive), hysteresis)
    start_s, held_angles = hand.now_s, []
    for period in range(round((3.0 + HOLD_S) / PERIOD_S)):
        follow_move(hand, move, hysteresis, PERIOD_S)
        if hand.now_s - start_s > 3.0 and period % 50 == 0:  # once a second through the hold
            contacts = hand.plant.contacts()
            assert contacts.touching[IMU_NAMES.index(f"{finger}_distal"), 0], hand.now_s - start_s
            assert contacts.force_n[0] > 0.5, hand.now_s - start_s
            assert contacts.held[0] == carried, hand.now_s - start_s
            held_angles.append(hand.plant.angle_rad[finger_joints].copy())
    outcome = move.outcome
    assert outcome is not None and outcome.summary().startswith(f"{last}: grasped in "), outcome
    # The proximal joint stands still against the ball; the distal one too, unless the tip slid along
    # the ball until the distal joint reached its target.
    assert f"{finger}_proximal" in outcome.held and set(outcome.held) <= {f"{finger}_proximal", f"{finger}_distal"}
    assert np.ptp(np.rad2deg(held_angles), axis=0).max() < 0.5  # still on the ball, not slipping or pressing on
    assert 0.5 < hand.plant.contacts().force_n[0] < 12.0
