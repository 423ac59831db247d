"""``osor gestures``: the gesture library as a table or JSON, without starting anything."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from osor_actuator import load_hand_model
from osor_gestures.library import GestureLibrary, load_gesture_library
from osor_kinematics import load_hand_kinematics
from osor_msgs_py.layout import JOINT_NAMES

from .outputs import unwritable


def gestures_document(library: GestureLibrary) -> dict:
    """``{"gestures": [{"name", "kind", "description", "targets_deg": {joint: degrees or null}}]}``;
    null for a joint that rests."""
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
        ]
    }


def run_gestures(as_json: bool, gallery: Path | None = None) -> int:
    if gallery is not None and (problem := unwritable(gallery)):
        print(f"osor gestures: cannot write {gallery}: {problem}", file=sys.stderr)
        return 1
    model, kinematics = load_hand_model(), load_hand_kinematics()
    library = load_gesture_library(model=model, kinematics=kinematics)
    if gallery is not None:
        from .gallery import plot_gallery

        plot_gallery(library, kinematics, model.rest_angle_rad, gallery)
        print(f"wrote {gallery}: {len(library.names)} gestures")
        return 0
    if as_json:
        print(json.dumps(gestures_document(library), indent=2, ensure_ascii=False))
        return 0
    width = max(len(name) for name in library.names)
    kind_width = max(len(g.kind) for g in library.gestures.values())
    for gesture in library.gestures.values():
        print(f"{gesture.name:<{width}}  {gesture.kind:<{kind_width}}  {gesture.description}")
    return 0
