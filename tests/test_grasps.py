"""The paper's single-finger ball test in simulation: each ball scene's gesture, run through the
whole pipeline (the simulated firmware and plant with contact, the driver's core and estimator, the
gesture's closed loop), closes its finger on the ball and presses it steadily for the paper's 30 s.
Held palm down, a single finger pushes the paper's 60 mm ball with nothing opposing it, so the held
check (``Contacts.held``) says it would not carry the ball, and that is never taken for a grasp; a
40 mm ball the middle finger presses against the palm is carried throughout. Hanging fingers down,
the hand opens, the 60 mm ball is put against its palm, and the middle or the index finger curls
under it (the scene's sequence): carried throughout; turned on its side, so that the ball would roll
off the palm, the ring finger, the pinky or the thumb in front of it carries it likewise. Thumb and
index pinch a limp tissue put between them, which only the two together hold."""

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
          "hook_ball_middle": ("middle", True), "hook_ball_index": ("index", True), "hook_ball_ring": ("ring", True),
          "hook_ball_pinky": ("pinky", True), "hook_ball_thumb": ("thumb", True)}  # fmt: skip


class _SceneRun:
    """A scene's simulated hand, rested 1 s, and its gesture run as the gesture node runs it: a
    sequence's steps before the last each settle and are held (``before_last``), then the last is
    followed period by period (``start_last``)."""

    def __init__(self, scene_name: str, library, kinematics, hand_model) -> None:
        self.scene = load_scene(scene_name)
        sim = dataclasses.replace(load_sim_settings(scene=self.scene), ticks_per_wake=4)
        self.hand = SimulatedHand(sim, kinematics, output_every=5)
        self.hand.run(1.0)
        self.inactive = tuple(j for j in range(len(JOINT_NAMES)) if j not in self.scene.active_joints)
        self.hysteresis = load_hysteresis()
        self.library, self.hand_model = library, hand_model
        sequence = library.sequences.get(self.scene.gesture)
        self.steps = sequence.steps if sequence else (SequenceStep(self.scene.gesture, 0.0),)

    def _move(self, gesture: str) -> GestureMove:
        plan = with_joints_vented(plan_gesture(self.library[gesture], self.hand_model), self.inactive)
        return GestureMove(
            plan, self.hand.samples[-1].pressure_pa, self.hand.now_s, duration_s=0.5, limits_pa=(-50e3, 140e3),
            closed_loop=ClosedLoopSettings(), settle=SettleSettings(), hysteresis=self.hysteresis,
        )  # fmt: skip

    def before_last(self) -> None:
        for step in self.steps[:-1]:
            before = self._move(step.gesture)
            while before.outcome is None:
                self.follow(before)
            for _ in range(round(step.hold_s / PERIOD_S)):
                self.follow(before)
            assert before.outcome.reached, before.outcome

    def start_last(self) -> GestureMove:
        return self._move(self.steps[-1].gesture)

    def follow(self, move: GestureMove) -> None:
        follow_move(self.hand, move, self.hysteresis, PERIOD_S)


@pytest.mark.parametrize("scene_name", sorted(SCENES))
def test_each_single_finger_closes_on_its_ball_and_presses_it_steadily_for_thirty_seconds(
    scene_name, library, kinematics, hand_model
):
    run = _SceneRun(scene_name, library, kinematics, hand_model)
    hand, steps = run.hand, run.steps
    finger, carried = SCENES[scene_name]
    finger_joints = [joint_index(f"{finger}_proximal"), joint_index(f"{finger}_distal")]
    run.before_last()
    contacts = hand.plant.contacts()
    assert contacts.placed[0], "the hand left no room for the ball"
    if len(steps) > 1:  # against the open hand's palm the ball would fall: the finger carries it
        assert not contacts.held[0]
    last = steps[-1].gesture
    move = run.start_last()
    start_s, held_angles = hand.now_s, []
    for period in range(round((3.0 + HOLD_S) / PERIOD_S)):
        run.follow(move)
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
    if carried:  # the finger's press is what carries it: without it the palm lets the ball go
        moments = hand.plant.held_moments_nm()
        moments[finger_joints] = 0.0
        assert not hand.plant.contact.contacts(hand.plant.angle_rad, moments).held[0]


def test_thumb_and_index_pinch_a_tissue_that_neither_holds_alone(library, kinematics, hand_model):
    run = _SceneRun("tissue", library, kinematics, hand_model)
    hand = run.hand
    run.before_last()
    assert hand.plant.contacts().placed[0], "the hand left no room for the tissue"
    move = run.start_last()
    start_s = hand.now_s
    while hand.now_s - start_s < 10.0:
        run.follow(move)
    outcome = move.outcome
    assert outcome is not None and outcome.summary().startswith("pinch_tissue: grasped in "), outcome
    contacts = hand.plant.contacts()
    assert contacts.touching[[IMU_NAMES.index("thumb_distal"), IMU_NAMES.index("index_distal")], 0].all()
    assert contacts.held[0]
    moments = hand.plant.held_moments_nm()
    for finger in ("thumb", "index"):  # either pad alone pushes the sheet off: not held
        without = moments.copy()
        without[[joint_index(f"{finger}_proximal"), joint_index(f"{finger}_distal")]] = 0.0
        alone = hand.plant.contact.contacts(hand.plant.angle_rad, without)
        assert not alone.held[0], finger
