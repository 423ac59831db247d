"""Objects a scene puts in front of the simulated hand: spheres, capped cylinders, boxes and sheets.

Each object is fixed in the palm base frame (``kinematics.yaml``: x along the middle finger, z out
of the back of the hand, so objects to grasp sit at negative z), from the start or from when the
hand leaves room for it (``placed_when_clear``). What the contact model needs of it is its signed
distance: metres from a point to its surface, negative inside. A sheet, such as the paper's tissue,
is a box a fraction of a millimetre thick that is limp: it bends where it is held and hangs from its
contacts, so holding it takes no moment (``drapes``); the other shapes are rigid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_config import ConfigNode
from osor_kinematics.rotations import from_yaw_pitch_roll

SHAPES = ("sphere", "cylinder", "box", "sheet")


@dataclass(frozen=True, eq=False)
class SceneObject:
    """One object: ``half_extent_m`` is (r, r, r) for a sphere, (r, r, half length) for a cylinder
    along its own z, and the half sizes for a box or a sheet (its thickness along its own z); the
    pose is the object frame in the palm base's. Objects compare by identity (their fields are
    arrays)."""

    name: str
    shape: str
    half_extent_m: np.ndarray  # (3,)
    position_m: np.ndarray  # (3,)
    palm_from_object: np.ndarray  # (3, 3)
    mass_kg: float
    friction: float
    placed_when_clear: bool = False  # not there until no segment overlaps it (osor_sim.contact)

    @property
    def drapes(self) -> bool:
        """Whether it is limp (a sheet): it bends between its contacts and hangs from them, so it
        is held where their forces balance its weight, with no moment to resist."""
        return self.shape == "sheet"

    def signed_distance_m(self, points_m: np.ndarray) -> np.ndarray:
        """Distance of each point (..., 3), palm base frame, to the surface; negative inside."""
        local = (points_m - self.position_m) @ self.palm_from_object  # R^T (p - c), row vectors
        if self.shape == "sphere":
            return np.linalg.norm(local, axis=-1) - self.half_extent_m[0]
        if self.shape == "cylinder":
            radial = np.hypot(local[..., 0], local[..., 1]) - self.half_extent_m[0]
            outside = np.stack([radial, np.abs(local[..., 2]) - self.half_extent_m[2]], axis=-1)
        else:
            outside = np.abs(local) - self.half_extent_m
        return np.linalg.norm(np.maximum(outside, 0.0), axis=-1) + np.minimum(outside.max(axis=-1), 0.0)


def load_objects(contact: ConfigNode) -> tuple[SceneObject, ...]:
    """The ``contact`` section of ``sim.yaml`` (or of a scene's ``sim``): its ``objects``, every
    entry range-checked."""
    entries = contact.raw("objects")
    if not isinstance(entries, list):
        raise contact.error("objects", f"expected a list of objects, got {entries!r}")
    objects = tuple(
        _load_object(ConfigNode(entry, contact.source, f"objects[{number}]"), number)
        for number, entry in enumerate(entries)
    )
    names = [o.name for o in objects]
    if len(set(names)) != len(names):
        raise contact.error("objects", f"object names must differ, got {names}")
    contact.check_unknown_keys()
    return objects


def _load_object(item: ConfigNode, number: int) -> SceneObject:
    shape = item.string("shape")
    if shape not in SHAPES:
        raise item.error("shape", f"{shape!r} is not one of {', '.join(SHAPES)}")
    if shape in ("box", "sheet"):
        size_mm = item.numbers("size_mm", length=3 if shape == "box" else 2)
        if min(size_mm) <= 0.0:
            raise item.error("size_mm", f"sizes must be positive, got {size_mm}")
        if shape == "sheet":
            size_mm.append(item.number("thickness_mm", low=0.01, high=2.0))
        half = np.array(size_mm) * 0.5e-3
    else:
        radius = item.number("diameter_mm", low=1.0, high=500.0) * 0.5e-3
        length = item.number("length_mm", low=1.0, high=1000.0) * 1e-3 if shape == "cylinder" else 2 * radius
        half = np.array([radius, radius, 0.5 * length])
    orientation = (
        np.deg2rad(item.numbers("yaw_pitch_roll_deg", length=3)) if "yaw_pitch_roll_deg" in item else np.zeros(3)
    )
    scene_object = SceneObject(
        name=item.string("name") if "name" in item else f"{shape}{number}",
        shape=shape,
        half_extent_m=half,
        position_m=np.array(item.numbers("position_mm", length=3)) * 1e-3,
        palm_from_object=from_yaw_pitch_roll(orientation),
        mass_kg=item.number("mass_kg", low=0.0, high=50.0),
        friction=item.number("friction", low=0.0, high=5.0),
        placed_when_clear=item.boolean("placed_when_clear") if "placed_when_clear" in item else False,
    )
    item.check_unknown_keys()
    return scene_object
