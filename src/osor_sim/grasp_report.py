"""What the simulated hand says about its scene's objects (pure, no I/O): a line for each object
whenever what touches it, or whether the hand would carry it (``Contacts.held``), has changed.

The gesture node judges a grasp from the joints alone (they stall against something); the
simulated hand knows the truth behind it, and says so on its own output, where a user of a scene
sees it next to the graph's."""

from __future__ import annotations

from osor_kinematics.hand import STANDARD_GRAVITY_M_S2
from osor_msgs_py.layout import IMU_NAMES

from .contact import Contacts
from .objects import SceneObject


class GraspReport:
    """Remembers what it last said of each object; ``lines`` says what has changed since."""

    def __init__(self, objects: tuple[SceneObject, ...]) -> None:
        self.objects = objects
        self._said: list[tuple[bool, tuple[str, ...], bool]] = [(True, (), False)] * len(objects)  # untouched

    def lines(self, contacts: Contacts) -> list[str]:
        """One line per object whose placing, touching segments or held state differ from the last said."""
        lines = []
        for number, scene_object in enumerate(self.objects):
            touching = tuple(IMU_NAMES[k] for k in contacts.touching[:, number].nonzero()[0])
            state = (bool(contacts.placed[number]), touching, bool(contacts.held[number]))
            if state == self._said[number]:
                continue
            self._said[number] = state
            lines.append(f"{scene_object.name}: {_describe(scene_object, contacts, number, touching)}")
        return lines


def _describe(scene_object: SceneObject, contacts: Contacts, number: int, touching: tuple[str, ...]) -> str:
    weight_n = scene_object.mass_kg * STANDARD_GRAVITY_M_S2
    if not contacts.placed[number]:
        return "waiting for the hand to leave room for it"
    if not touching:
        return "untouched"
    pressed = f"{', '.join(touching)} touching, pressing {contacts.force_n[number]:.1f} N"
    if contacts.held[number]:
        return f"carried ({pressed})"
    return f"not carried ({pressed}; {contacts.unbalanced_n[number]:.2f} N of its {weight_n:.2f} N weight unbalanced)"
