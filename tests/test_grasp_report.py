"""What the simulated hand says about its scene's objects: a line when what touches an object, or
whether it is carried, changes; nothing while that stays the same."""

from __future__ import annotations

import numpy as np

from osor_msgs_py.layout import IMU_NAMES, NUM_CHAMBERS, NUM_IMUS
from osor_sim.contact import Contacts
from osor_sim.grasp_report import GraspReport
from osor_sim.objects import SceneObject

BALL = SceneObject("ball", "sphere", np.full(3, 0.02), np.zeros(3), np.eye(3), 0.05, 0.8)
CUP = SceneObject("cup", "cylinder", np.array([0.04, 0.04, 0.05]), np.zeros(3), np.eye(3), 0.2, 0.5)


def _contacts(touching: dict[str, list[str]], force_n, unbalanced_n, held, placed=(True, True)) -> Contacts:
    table = np.zeros((NUM_IMUS, 2), dtype=bool)
    for number, name in enumerate(("ball", "cup")):
        table[[IMU_NAMES.index(s) for s in touching.get(name, [])], number] = True
    return Contacts(
        np.array(force_n, float),
        table,
        np.zeros(NUM_CHAMBERS, bool),
        np.array(unbalanced_n, float),
        np.array(held),
        np.array(placed),
    )


def test_each_change_is_said_once_and_nothing_else():
    report = GraspReport((BALL, CUP))
    assert report.lines(_contacts({}, [0, 0], [0.49, 1.96], [False, False])) == []  # untouched, as at start
    pressed = _contacts({"ball": ["middle_distal"]}, [1.5, 0], [0.3, 1.96], [False, False])
    assert report.lines(pressed) == [
        "ball: not carried (middle_distal touching, pressing 1.5 N; 0.30 N of its 0.49 N weight unbalanced)"
    ]
    assert report.lines(pressed) == []
    carried = _contacts({"ball": ["palm_base", "middle_distal"]}, [2.3, 0], [0.0, 1.96], [True, False])
    assert report.lines(carried) == ["ball: carried (palm_base, middle_distal touching, pressing 2.3 N)"]
    both = _contacts({"ball": ["palm_base", "middle_distal"], "cup": ["thumb_distal"]}, [2.4, 3.0], [0.0, 1.0],
                     [True, False])  # fmt: skip
    assert report.lines(both) == [
        "cup: not carried (thumb_distal touching, pressing 3.0 N; 1.00 N of its 1.96 N weight unbalanced)"
    ]  # the ball's force moved, but not what touches it nor whether it is carried
    assert report.lines(_contacts({}, [0, 0], [0.49, 1.96], [False, False])) == ["ball: untouched", "cup: untouched"]


def test_an_object_waiting_for_room_is_said_to_wait_then_placed():
    report = GraspReport((BALL, CUP))
    waiting = _contacts({}, [0, 0], [0.49, 1.96], [False, False], placed=(True, False))
    assert report.lines(waiting) == ["cup: waiting for the hand to leave room for it"]
    assert report.lines(waiting) == []
    assert report.lines(_contacts({}, [0, 0], [0.49, 1.96], [False, False])) == ["cup: untouched"]
