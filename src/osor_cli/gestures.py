"""``osor gestures``: the gesture library as a table or JSON, or one gesture or sequence described,
without starting anything."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from osor_actuator import HandModel, load_hand_model
from osor_config.parameters import closest
from osor_gestures.library import Gesture, GestureLibrary, Sequence, load_gesture_library
from osor_gestures.planner import plan_gesture
from osor_kinematics import load_hand_kinematics
from osor_msgs_py.layout import JOINT_NAMES

from .outputs import unwritable


def gestures_document(library: GestureLibrary) -> dict:
    """``{"gestures": [{"name", "kind", "description", "targets_deg": {joint: degrees or null}}],
    "sequences": [{"name", "description", "steps": [{"gesture", "hold_s", "transition_s"}]}]}``;
    null for a joint that rests, or a step moved over the gesture node's default time."""
    return {
        "gestures": [
            {
                "name": gesture.name,
                "kind": gesture.kind,
                "description": gesture.description,
                "targets_deg": {
                    joint: None if np.isnan(angle) else round(float(np.rad2deg(angle)), 3)
                    for joint, angle in zip(JOINT_NAMES, gesture.target_rad, strict=True)
                },
            }
            for gesture in library.gestures.values()
        ],
        "sequences": [
            {
                "name": sequence.name,
                "description": sequence.description,
                "steps": [
                    {"gesture": step.gesture, "hold_s": step.hold_s, "transition_s": step.transition_s}
                    for step in sequence.steps
                ],
            }
            for sequence in library.sequences.values()
        ],
    }


def describe_gesture(gesture: Gesture, model: HandModel) -> list[str]:
    """A gesture's kind, description, and each joint's target with the pressure planned for it on
    the nominal print (a resting joint: vented)."""
    plan = plan_gesture(gesture, model)
    lines = [f"{gesture.name} ({gesture.kind}): {gesture.description}"]
    width = max(len(joint) for joint in JOINT_NAMES)
    lines.append(f"{'joint':<{width}}  target deg  planned kPa")
    for joint, target_rad, pressure_pa in zip(JOINT_NAMES, gesture.target_rad, plan.pressure_pa, strict=True):
        target = "rests" if np.isnan(target_rad) else f"{np.rad2deg(target_rad):.1f}"
        lines.append(f"{joint:<{width}}  {target:>10}  {pressure_pa / 1e3:>11.1f}")
    if plan.unreachable:
        lines.append(f"beyond reach, held at the pressure limit: {', '.join(plan.unreachable)}")
    lines.append("(pressures for the nominal print; with actuator_calibration_file the gesture node plans for yours)")
    return lines


def describe_sequence(sequence: Sequence) -> list[str]:
    """A sequence's description and its steps: each gesture, how long its move takes if it sets
    that, and how long it is held once settled."""
    lines = [f"{sequence.name} (sequence): {sequence.description}"]
    for number, step in enumerate(sequence.steps, start=1):
        move = "" if step.transition_s is None else f", moved in {step.transition_s:g} s"
        lines.append(f"{number}. {step.gesture}{move}, held {step.hold_s:g} s once settled")
    return lines


def run_gestures(as_json: bool, gallery: Path | None = None, name: str | None = None) -> int:
    if gallery is not None and (problem := unwritable(gallery)):
        print(f"osor gestures: cannot write {gallery}: {problem}", file=sys.stderr)
        return 1
    model, kinematics = load_hand_model(), load_hand_kinematics()
    library = load_gesture_library(model=model, kinematics=kinematics)
    if name is not None:
        if name in library.sequences:
            print("\n".join(describe_sequence(library.sequences[name])))
        elif name in library.gestures:
            print("\n".join(describe_gesture(library.gestures[name], model)))
        else:
            known = [*library.names, *library.sequences]
            print(f"osor gestures: unknown gesture or sequence {name!r}; {closest(name, known)}", file=sys.stderr)
            return 1
        return 0
    if gallery is not None:
        from .gallery import plot_gallery

        plot_gallery(library, kinematics, model.rest_angle_rad, gallery)
        print(f"wrote {gallery}: {len(library.names)} gestures")
        return 0
    if as_json:
        print(json.dumps(gestures_document(library), indent=2, ensure_ascii=False))
        return 0
    rows = [(g.name, g.kind, g.description) for g in library.gestures.values()]
    rows += [(s.name, "sequence", s.description) for s in library.sequences.values()]
    width = max(len(row[0]) for row in rows)
    kind_width = max(len(row[1]) for row in rows)
    for row_name, kind, description in rows:
        print(f"{row_name:<{width}}  {kind:<{kind_width}}  {description}")
    return 0
