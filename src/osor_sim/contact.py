"""The hand's segments against a scene's fixed objects: joints stop where a segment meets an object.

Geometry. Each of the 13 segments is a swept sphere of radius ``kinematics.segment_radius_m`` around the
lines from its hinge to its children's hinges (or its fingertip), sampled at a few points, in the
palm base frame the objects are fixed in. Its clearance to an object is the objects' signed
distance at those points minus the radius.

Motion. The plant moves every joint toward its quasi-static angle; ``resolve`` then takes that
step joint by joint from the palm outwards (``HandKinematics.levels``): a joint takes its step
unless it would carry a segment of its subtree (its own and every one beyond it, at their
previous angles) into an object, and is otherwise stopped where the first of them touches.
Objects are rigid and never move, so a joint stopped this way stays in contact for as long as its
actuator pushes (or until another joint carries its subtree off the object), and opens freely. Far
from every object nothing is computed: no point of a subtree moves farther than the joint's step
times the subtree's reach, so once the clearance is known, steps are only summed until they could
have used it up.

Sliding. A finger held at one point by both its joints (and touching nowhere else) is statically
determinate: its two moments fix the normal force N and the tangential force T (in the finger's
plane) at that point, the point of its skeleton nearest the object. Where ``|T|`` exceeds the
object's friction coefficient times N, the tip cannot stick: ``slide`` re-poses the finger along
the surface (that point keeps touching) to where friction just holds it, ``|T| = friction N``. On
a frictionless object that is the AOB model's blocked-force pose (``osor_actuator.blocked``), and
its force.

Force. The finger is as compliant as its actuator: a stopped joint presses with the moment its
actuator exerts at the angle it is held at, ``M = p V'(b) - U'(b)`` (``HandModel.held_moments_nm``),
and the contact's force F balances it: ``((c - o) x F) . a = -M`` (contact point c on the object's
surface, hinge o, hinge axis a). A finger held by both its joints at one point has its exact F from
the balance above. Any other contact (object and sample point) takes the least F that balances the
moments of the joints it stops, as an isotropically compliant contact would, its tangential part
cut to the friction cone's edge; its normal part is the contact's force.

Placing. An object is fixed from the start, clear of the resting hand, or (``placed_when_clear``)
waits until no segment overlaps it, as an object is put into a hand that has opened for it: until
then it is not there at all (``placed``), and ``place_waiting`` puts it there.

Held. The objects themselves never move; whether the hand would hold one is whether forces at its
contacts could balance its weight (at its centre; gravity as sim.yaml mounts the palm base),
force and torque: each actuated contact pushing with at most its normal force (a finger the object
gives way from pushes less) and any tangential force and moment about its normal within friction (a
soft pad's, ``CONTACT_TORSION_M``), and the palm base, rigid, pushing back along any direction of
its friction cone (``statics.unbalanced_load``). Two fingers pushing an object the same way hold
nothing, whatever friction times their force adds up to. A limp sheet (``SceneObject.drapes``)
hangs from its contacts, so only their forces need to balance its weight.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from osor_config import ConfigError
from osor_kinematics import HandKinematics
from osor_kinematics.hand import STANDARD_GRAVITY_M_S2
from osor_msgs_py.layout import (
    FINGERS,
    IMU_NAMES,
    JOINT_CHILD_IMU,
    JOINT_PARENT_IMU,
    NUM_IMUS,
    NUM_JOINTS,
    joint_index,
)

from .objects import SceneObject
from .statics import ObjectContacts, contact_normal_force, cross, solve_2x2, unbalanced_load

#: Sample points per line of a segment's skeleton (hinge to a child's hinge or to a fingertip).
POINTS_PER_LINE = 6
#: False-position steps toward where a joint's step first meets an object (the clearance is close
#: to linear over one step; the joint ends on the free side of the last bracket).
FALSE_POSITION_STEPS = 4
#: A segment this close to an object touches it (a stopped joint ends just short of contact).
TOUCHING_M = 1e-4
#: A joint held where it stopped is let go once its subtree is this far from every object (it
#: moves on until it touches again).
RELEASED_M = 2e-4
#: A held finger slides once its tangential force exceeds friction times its normal force by this
#: fraction, and slides to where it no longer does.
SLIP_TOLERANCE = 1e-6
#: A sliding finger's contact point keeps this clearance: touching, on the free side.
SLIDING_M = 0.5 * TOUCHING_M
#: The lever of a contact's torsional friction (m): a soft segment's patch resists turning about
#: the contact's normal with up to friction x N x this (Hertz: 3 pi / 16 of a patch radius of about
#: 2 mm for newtons on a 9 mm TPU segment).
CONTACT_TORSION_M = 1e-3
#: The share of an object's weight that may stay unbalanced where the hand holds it (the balance
#: is solved iteratively; the contact model is coarser than this). Of its weight alone: a light
#: object pressed hard is held only where its weight, not the presses, is balanced.
BALANCE_TOLERANCE = 1e-2
#: Probes along each skeleton line where a sliding finger's contact point is sought.
_SKELETON_PROBES = 17
#: Largest change of a joint angle in one step of a slide (a longer Newton step is shortened).
MAX_SLIDE_STEP_RAD = 0.05
_SLIDE_NUDGE_RAD = 1e-6
_NORMAL_STEP_M = 1e-6
#: A point, then a normal step along +x, +y, +z, then along -x, -y, -z: the signed distance and its
#: central-difference gradient (the outward normal) in one evaluation.
_PROBE_OFFSETS_M = np.concatenate([np.zeros((1, 3)), np.eye(3), -np.eye(3)]) * _NORMAL_STEP_M
#: The frame contact is computed in: the palm base's, where the objects are fixed.
_PALM_BASE = np.eye(3)


@dataclass(frozen=True)
class Contacts:
    """What the objects feel: the normal force the actuators press on each with (N, summed over its
    contacts), which segments touch it, the joints the objects hold back, and whether the hand
    could hold each against its weight."""

    force_n: np.ndarray  # (objects,)
    touching: np.ndarray  # (13, objects) bool
    stopped: np.ndarray  # (12,) bool
    unbalanced_n: np.ndarray  # (objects,): the least wrench (N) the contacts leave on it
    held: np.ndarray  # (objects,) bool: unbalanced_n within BALANCE_TOLERANCE of the weight
    placed: np.ndarray  # (objects,) bool: there (False: waiting for the hand to leave room)


class HandContact:
    """Segments as swept spheres against fixed objects; see the module docstring."""

    def __init__(self, kinematics: HandKinematics, objects: tuple[SceneObject, ...]) -> None:
        self.kinematics = kinematics
        self.objects = objects
        self.placed = np.array([not o.placed_when_clear for o in objects], dtype=bool)
        self._friction = np.array([o.friction for o in objects])
        # Gravity in the palm base frame, the hand mounted as the plant has it (sim.yaml).
        self._gravity_unit = kinematics.palm_base_in_world.T @ np.array([0.0, 0.0, -1.0])
        self.radius_m = kinematics.segment_radius_m
        points, owner = [], []
        for segment in range(NUM_IMUS):
            ends = [kinematics.joint_origin_m[j] for j in range(NUM_JOINTS) if JOINT_PARENT_IMU[j] == segment]
            name = IMU_NAMES[segment]
            if name.endswith("_distal"):
                ends.append(kinematics.fingertip_m[FINGERS.index(name.removesuffix("_distal"))])
            for end in ends:
                points.append(np.linspace(0.0, 1.0, POINTS_PER_LINE)[:, None] * end)
                owner += [segment] * POINTS_PER_LINE
        self._points_m = np.concatenate(points)  # (P, 3) in their segments' frames
        self._owner = np.array(owner)  # ascending: each segment's points are contiguous
        self._segment_starts = np.searchsorted(self._owner, np.arange(NUM_IMUS))
        # subtree[j, k]: segment k moves with joint j.
        subtree = np.zeros((NUM_JOINTS, NUM_IMUS), dtype=bool)
        for j in range(NUM_JOINTS):
            below = {int(JOINT_CHILD_IMU[j])}
            while grown := {int(JOINT_CHILD_IMU[c]) for c in range(NUM_JOINTS) if JOINT_PARENT_IMU[c] in below} - below:
                below |= grown
            subtree[j, sorted(below)] = True
        subtree[:, 0] = False  # the palm base never moves
        self._subtree = subtree
        # The first sample of each line of each joint's subtree (a line's samples are contiguous).
        line_owner = self._owner[::POINTS_PER_LINE]
        self._line_starts = [np.flatnonzero(subtree[j][line_owner]) * POINTS_PER_LINE for j in range(NUM_JOINTS)]
        self._palm_line_starts = np.flatnonzero(line_owner == 0) * POINTS_PER_LINE
        # A signed distance changes by no more than the distance moved, so a line whose samples all
        # clear an object by more than half their spacing cannot touch it between them.
        self._palm_half_spacing_m = (
            0.5
            * np.array(
                [np.linalg.norm(self._points_m[start + POINTS_PER_LINE - 1]) for start in self._palm_line_starts]
            )
            / (POINTS_PER_LINE - 1)
        )
        # Each finger's (proximal, distal) joint: its distal joint hangs from its proximal one.
        self._finger_pairs = np.array(
            [(joint_index(f"{finger}_proximal"), joint_index(f"{finger}_distal")) for finger in FINGERS]
        )
        # How far a point of each joint's subtree can be from its hinge: the lengths of the longest
        # chain of lines below it, plus the radius (any pose: the triangle inequality).
        line_m = {
            k: max([float(np.linalg.norm(p)) for p in self._points_m[self._owner == k]], default=0.0)
            for k in range(NUM_IMUS)
        }
        reach = np.zeros(NUM_JOINTS)
        for level in reversed(kinematics.levels):
            for j in level:
                below = [reach[c] for c in range(NUM_JOINTS) if JOINT_PARENT_IMU[c] == JOINT_CHILD_IMU[j]]
                reach[j] = line_m[int(JOINT_CHILD_IMU[j])] + max(below, default=0.0)
        self._reach_m = reach + self.radius_m
        self._margin_m = -np.inf  # clearance left since the last computed one (none yet)
        # How far the hand must still move before a waiting object can be clear of it, and the
        # angles that was known at (none yet).
        self._overlap_left_m = 0.0
        self._overlap_angle_rad = np.zeros(NUM_JOINTS)
        self._free = np.zeros(NUM_JOINTS, dtype=bool)
        self.stopped = self._free
        self._push_sign = np.zeros(NUM_JOINTS)  # the direction each stopped joint was stepping in
        # slide's grips at the angles and stops it last saw: (angles, stopped, grips, levers)
        self._held_grips: tuple | None = None

    @property
    def waiting(self) -> bool:
        """Some object waits for the hand to leave room for it."""
        return not self.placed.all()

    def place_waiting(self, angle_rad: np.ndarray) -> None:
        """Put each waiting object no segment overlaps at ``angle_rad`` in place. A segment moves no
        farther than the joints' steps times their reach, so while the hand has not moved as far as
        the least overlap left, nothing is computed."""
        self._overlap_left_m -= float(np.abs(angle_rad - self._overlap_angle_rad) @ self._reach_m)
        self._overlap_angle_rad = angle_rad.copy()
        if self._overlap_left_m > 0.0:
            return
        distance = self._geometry(angle_rad, placed_only=False)[3]
        clearance = self._segment_clearance(distance).min(axis=0)  # (objects,)
        room = ~self.placed & (clearance >= 0.0)
        if room.any():
            self.placed |= room
            self._margin_m = -np.inf  # the clearance to the new object is not known yet
        self._overlap_left_m = -float(clearance[~self.placed].max()) if self.waiting else 0.0

    def check_clear(self, angle_rad: np.ndarray) -> None:
        """Refuse objects placed from the start that overlap the hand at ``angle_rad`` (its rest): a
        segment cannot start inside a rigid object. One that waits for room may overlap any segment
        but the palm base, which never moves out of its way."""
        clearance = self._segment_clearance(self._geometry(angle_rad, placed_only=False)[3])
        clearance[1:, ~self.placed] = np.inf
        if (clearance < 0.0).any():
            segment, number = np.unravel_index(int(clearance.argmin()), clearance.shape)
            raise ConfigError(
                f"object {self.objects[number].name}: overlaps the {IMU_NAMES[segment]} segment of the resting "
                f"hand by {-clearance[segment, number] * 1e3:.1f} mm; move it away from the hand"
            )

    def _geometry(
        self, angle_rad: np.ndarray, with_distances: bool = True, placed_only: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        """Segment orientations (..., 13, 3, 3) and hinges (..., 13, 3), the skeleton's sample
        points (..., P, 3) and (``with_distances``) their signed distances to each object (..., P,
        objects; infinite to one not placed yet, unless not ``placed_only``), at ``angle_rad``
        (..., 12): any leading axes are one batched pass."""
        world = self.kinematics.segment_orientations(angle_rad, _PALM_BASE)
        origin = self.kinematics.segment_origins(world)
        points = origin[..., self._owner, :] + np.einsum(
            "...pij,pj->...pi", world[..., self._owner, :, :], self._points_m
        )
        if not with_distances:
            return world, origin, points, None
        distance = np.stack([o.signed_distance_m(points) for o in self.objects], axis=-1)
        return world, origin, points, np.where(self.placed | (not placed_only), distance, np.inf)

    def _segment_clearance(self, distance_m: np.ndarray) -> np.ndarray:
        """(..., 13, objects) from the points' signed distances: each segment's nearest, less its radius."""
        return np.minimum.reduceat(distance_m - self.radius_m, self._segment_starts, axis=-2)

    def clearance_m(self, angle_rad: np.ndarray) -> np.ndarray:
        """(..., 13, objects): each segment's clearance to each object at ``angle_rad`` (..., 12);
        negative: inside."""
        return self._segment_clearance(self._geometry(angle_rad)[3])

    def _joint_clearance(self, angle_rad: np.ndarray, joints: np.ndarray) -> np.ndarray:
        """Each of ``joints``' smallest clearance over its subtree's segments and every object."""
        nearest = self.clearance_m(angle_rad).min(axis=1)
        return np.where(self._subtree[joints], nearest, np.inf).min(axis=1)

    def resolve(self, previous_rad: np.ndarray, proposed_rad: np.ndarray) -> np.ndarray:
        """The angles after a step from ``previous_rad`` (touching nothing) toward ``proposed_rad``,
        with every joint whose step meets an object stopped where it does (``stopped``)."""
        motion_m = float(np.abs(proposed_rad - previous_rad) @ self._reach_m)
        if motion_m < self._margin_m:  # too far from every object to reach one in this step
            self._margin_m -= motion_m
            self.stopped = self._free
            return proposed_rad
        # In a grasp, the joints stopped last step push on: held where they are, the step is clear.
        # That is tried with the whole step, in one batched pass (the palm base never moves).
        step = proposed_rad - previous_rad
        held = self.stopped & (step * self._push_sign > 0.0)
        candidates = (
            np.stack([proposed_rad, np.where(held, previous_rad, proposed_rad)]) if held.any() else proposed_rad[None]
        )
        clearance = self.clearance_m(candidates).min(axis=2)  # (candidates, 13) over the objects
        nearest = clearance[:, 1:].min(axis=1)
        if nearest[0] >= 0.0:
            self._margin_m = float(nearest[0])
            self.stopped = self._free
            return proposed_rad
        if held.any() and nearest[1] >= 0.0:
            # A held joint whose subtree another joint has carried off every object is let go: it
            # is held back by nothing, and moves on from the next step.
            subtree_clearance = np.where(self._subtree, clearance[1], np.inf).min(axis=1)
            self.stopped = held & (subtree_clearance < RELEASED_M)
            self._margin_m = 0.0
            return candidates[1]
        angle = previous_rad.copy()
        stopped = np.zeros(NUM_JOINTS, dtype=bool)
        for level in self.kinematics.levels:
            angle[level] = proposed_rad[level]
            clearance = self._joint_clearance(angle, level)
            hit = clearance < 0.0
            if hit.any():
                joints = level[hit]
                angle[joints] = self._first_touch(
                    angle, joints, previous_rad[joints], proposed_rad[joints], clearance[hit]
                )
                stopped[joints] = True
        self.stopped = stopped
        self._push_sign = np.sign(step)
        self._margin_m = 0.0
        return angle

    def _first_touch(
        self, angle: np.ndarray, joints: np.ndarray, start: np.ndarray, end: np.ndarray, end_clearance: np.ndarray
    ) -> np.ndarray:
        """Angles of ``joints`` on their steps from ``start`` (clear) to ``end`` (inside an object),
        just short of where they touch, by false position on the fraction of the step."""
        free, blocked = np.zeros(len(joints)), np.ones(len(joints))
        free_clearance = self._joint_clearance(_with(angle, joints, start), joints)
        blocked_clearance = end_clearance
        for _ in range(FALSE_POSITION_STEPS):
            drop = free_clearance - blocked_clearance  # > 0 unless another segment decides; then halve
            share = np.divide(free_clearance, drop, out=np.full(len(joints), 0.5), where=drop > 0.0)
            fraction = free + (blocked - free) * np.clip(share, 0.0, 1.0)
            clearance = self._joint_clearance(_with(angle, joints, start + fraction * (end - start)), joints)
            clear = clearance >= 0.0
            free, free_clearance = np.where(clear, fraction, free), np.where(clear, clearance, free_clearance)
            blocked, blocked_clearance = (
                np.where(clear, blocked, fraction),
                np.where(clear, blocked_clearance, clearance),
            )
        return start + free * (end - start)

    def slide(self, angle_rad: np.ndarray, held_moment_nm: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        """``angle_rad`` (after ``resolve``) with every finger held at one point by both its joints
        moved along the object's surface while its actuators push along it harder than friction
        holds (``|T| > friction N``), toward where friction just holds it. ``held_moment_nm`` gives
        the actuators' moments at any angles (..., 12).

        One Newton step per call (per plant step) on the finger's two angles keeps the point of its
        skeleton nearest the object touching (clearance ``SLIDING_M``) and moves its tangential
        force toward the friction cone's edge: a slide converges over a few steps, and moves at
        most ``MAX_SLIDE_STEP_RAD`` a step. A finger whose step would end inside an object (or that
        finds no direction to slide in) stays where it is for this step."""
        if not self.stopped[self._finger_pairs].all(axis=1).any():
            return angle_rad
        cached = self._held_grips
        if cached is not None and np.array_equal(cached[0], angle_rad) and np.array_equal(cached[1], self.stopped):
            # The hand has not moved since the last call (a finger sticks while its pressure
            # changes): the grips and their levers stand, and the forces cost one moment evaluation.
            grips, levers = cached[2], cached[3]
            if grips is None:
                return angle_rad
            normal_n, tangential_n = _balance(levers, held_moment_nm(angle_rad[None])[:, grips[0]])
            if not self._slipping(grips[1], normal_n[0], tangential_n[0]).any():
                return angle_rad
        # The angles, and with every finger's proximal, then distal joint nudged, in one batch: the
        # first for the grips and their forces, all three for a Newton step (fingers are independent).
        poses = np.repeat(angle_rad[None], 3, axis=0)
        poses[1, self._finger_pairs[:, 0]] += _SLIDE_NUDGE_RAD
        poses[2, self._finger_pairs[:, 1]] += _SLIDE_NUDGE_RAD
        world, origin, points, _ = self._geometry(poses, with_distances=False)
        grips = self._grips(np.stack([o.signed_distance_m(points[0]) for o in self.objects], axis=-1))
        if grips is None:
            self._held_grips = (angle_rad.copy(), self.stopped.copy(), None, None)
            return angle_rad
        pairs, obj, _ = grips
        levers, clearance, _ = self._pair_levers((world, origin, points), pairs, obj)
        normal_n, tangential_n = _balance(levers, held_moment_nm(poses)[:, pairs])  # (3, F) each
        self._held_grips = (angle_rad.copy(), self.stopped.copy(), grips, tuple(lever[:1] for lever in levers))
        slipping = self._slipping(obj, normal_n[0], tangential_n[0])
        if not slipping.any():
            return angle_rad
        cone_edge = np.sign(tangential_n[0]) * self._friction[obj]  # the side of the cone each finger slides to
        residual = np.stack([clearance - SLIDING_M, tangential_n - cone_edge * normal_n], axis=-1)[:, slipping]
        # Columns: the residuals' change with the proximal, then the distal angle.
        by_proximal, by_distal = (
            (residual[1] - residual[0]) / _SLIDE_NUDGE_RAD,
            (residual[2] - residual[0]) / _SLIDE_NUDGE_RAD,
        )
        jacobian = (by_proximal[:, 0], by_distal[:, 0], by_proximal[:, 1], by_distal[:, 1])
        # A finger with no direction to slide in (a singular balance) stays where it is.
        step = np.nan_to_num(-np.stack(solve_2x2(jacobian, (residual[0, :, 0], residual[0, :, 1])), axis=-1), nan=0.0)
        # A long step is shortened along its own direction (the touch stays first order right).
        step *= np.minimum(1.0, MAX_SLIDE_STEP_RAD / np.maximum(np.abs(step).max(axis=-1, keepdims=True), 1e-300))
        sliding = pairs[slipping]
        angle = angle_rad.copy()
        angle[sliding.ravel()] += step.ravel()
        clearance = self.clearance_m(angle)  # (13, objects)
        subtree_clearance = np.where(self._subtree[sliding[:, 0]][:, :, None], clearance[None], np.inf).min(axis=(1, 2))
        inside = sliding[subtree_clearance < 0.0].ravel()
        angle[inside] = angle_rad[inside]
        return angle

    def _slipping(self, obj: np.ndarray, normal_n: np.ndarray, tangential_n: np.ndarray) -> np.ndarray:
        """Which grips push along the surface harder than their object's friction holds."""
        return np.abs(tangential_n) > self._friction[obj] * normal_n * (1.0 + SLIP_TOLERANCE)

    def finger_loads(
        self, angle_rad: np.ndarray, held_moment_nm: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The fingers held at one point by both joints at ``angle_rad`` (after ``resolve`` and
        ``slide``), as (proximal, distal) joint pairs (F, 2), with the normal and the tangential force
        (N, (F,) each) that balance the actuators' moments ``held_moment_nm`` (12,) there: what
        ``slide`` keeps inside the friction cone, ``|T| <= friction N``."""
        grips = self._finger_loads(self._geometry(angle_rad), held_moment_nm)
        return grips.pairs, grips.normal_n, grips.tangential_n

    def _finger_loads(
        self, geometry: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], held_moment_nm: np.ndarray
    ) -> _Grips:
        """``finger_loads`` from a pose's ``_geometry``, with each grip's object and contact."""
        world, origin, points, distance = geometry
        grips = self._grips(distance)
        if grips is None:
            empty = np.zeros(0, dtype=int)
            return _Grips(np.zeros((0, 2), dtype=int), empty, empty, *np.zeros((2, 0)), *np.zeros((2, 0, 3)))
        pairs, obj, segment = grips
        levers, _, (contact_m, normal) = self._pair_levers((world[None], origin[None], points[None]), pairs, obj)
        normal_n, tangential_n = _balance(levers, held_moment_nm[None, pairs])
        return _Grips(pairs, obj, segment, normal_n[0], tangential_n[0], contact_m[0], normal[0])

    def _grips(self, distance: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The fingers held at one contact by both joints, from the sample points' distances to the
        objects: (pairs (F, 2) proximal and distal joint, object (F,), the segment touching it (F,)),
        or None. A finger touching at a second point too is held at two, which its two moments
        cannot resolve: not a grip."""
        pairs = self._finger_pairs[self.stopped[self._finger_pairs].all(axis=1)]
        if not len(pairs):
            return None
        obj, point = self._nearest(distance, pairs.ravel())
        touching = (distance - self.radius_m < TOUCHING_M).any(axis=-1)  # (P,) any object
        points_touching = (self._subtree[pairs[:, 0]][:, self._owner] & touching).sum(axis=1)
        same = (obj[0::2] == obj[1::2]) & (point[0::2] == point[1::2]) & (points_touching <= 1)
        if not same.any():
            return None
        return pairs[same], obj[0::2][same], self._owner[point[0::2][same]]

    def _nearest(self, distance: np.ndarray, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each of ``joints``' contact: the object and the sample point of its subtree nearest it."""
        count = len(self.objects)
        in_subtree = self._subtree[joints][:, self._owner]  # (J, P)
        masked = np.where(in_subtree[:, :, None], distance[None], np.inf).reshape(len(joints), -1)
        nearest = masked.argmin(axis=1)
        return nearest % count, nearest // count

    def _surface(self, at_m: np.ndarray, obj: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For sample points ``at_m`` (..., C, 3) against object ``obj`` (each (C,)): the nearest
        surface point (..., C, 3), the outward normal there and the sample point's clearance (..., C)."""
        # Each point and its six neighbours a small step away along the axes, in one evaluation.
        probes = at_m[..., None, :] + _PROBE_OFFSETS_M  # (..., C, 7, 3)
        values = np.stack([self.objects[o].signed_distance_m(probes[..., c, :, :]) for c, o in enumerate(obj)], axis=-2)
        distance = values[..., 0]
        gradient = values[..., 1:4] - values[..., 4:7]
        normal = gradient / np.maximum(np.sqrt((gradient * gradient).sum(axis=-1, keepdims=True)), 1e-12)
        return at_m - distance[..., None] * normal, normal, distance - self.radius_m

    def _skeleton_nearest(self, points_m: np.ndarray, lines: list[np.ndarray], obj: np.ndarray) -> np.ndarray:
        """(K, F, 3): in each of K poses (sample points (K, P, 3)), the point of each of F sets of
        skeleton lines (their first samples' indices, ``lines``) nearest its object: the lines
        sampled finely, and the nearest sample refined by the parabola through it and its
        neighbours. Unlike the sample points it moves smoothly as a finger slides, so a slide keeps
        it, not a sample, touching; and it is where a line meets a round object."""
        nearest = np.empty((len(points_m), len(lines), 3))
        fraction = np.linspace(0.0, 1.0, _SKELETON_PROBES)
        for f, (starts, o) in enumerate(zip(lines, obj, strict=True)):
            start = points_m[:, starts]  # (K, L, 3)
            along = points_m[:, starts + POINTS_PER_LINE - 1] - start
            distance = self.objects[o].signed_distance_m(start[:, :, None] + fraction[:, None] * along[:, :, None])
            flat = distance.reshape(len(points_m), -1).argmin(axis=1)
            line, probe = np.divmod(flat, _SKELETON_PROBES)
            inner = np.clip(probe, 1, _SKELETON_PROBES - 2)
            rows = np.arange(len(points_m))
            below, here, above = (distance[rows, line, inner + k] for k in (-1, 0, 1))
            curvature = below - 2.0 * here + above
            with np.errstate(divide="ignore", invalid="ignore"):
                vertex = fraction[inner] + np.clip(0.5 * (below - above) / curvature, -1.0, 1.0) * fraction[1]
            # Where the distance is straight along the line (a flat face), the nearest probe is it.
            at = np.where(curvature > 0.0, vertex, fraction[probe])
            nearest[:, f] = start[rows, line] + at[:, None] * along[rows, line]
        return nearest

    def _pair_levers(
        self, geometry: tuple[np.ndarray, np.ndarray, np.ndarray], pairs: np.ndarray, obj: np.ndarray
    ) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """The levers (proximal normal, proximal tangent, distal normal, distal tangent; m, each
        (K, F)) of a normal and a tangential force at each finger's contact (the point of its
        skeleton nearest its object, the tangent along the surface in the finger's plane) about its
        two hinges, the contact's clearance (K, F), and the contact: its point on the object's
        surface and the outward normal there (K, F, 3 each)."""
        world, origin, points = geometry
        subtrees = [self._line_starts[joint] for joint in pairs[:, 0]]
        contact_m, normal, clearance = self._surface(self._skeleton_nearest(points, subtrees, obj), obj)
        child = JOINT_CHILD_IMU[pairs]  # (F, 2): the proximal and distal segment
        axis = world[:, child[:, 0]][..., 1]  # (K, F, 3): both hinges of a finger are parallel
        # A force along d at c turns joint j by ((c - o_j) x d) . a = (c - o_j) . (d x a). For the
        # normal, d x a = n x a; for the tangent t = (a x n) / |a x n|, t x a = (n - (n . a) a) / |a x n|.
        normal_turn = cross(normal, axis)
        tangent_turn = (normal - (normal * axis).sum(axis=-1, keepdims=True) * axis) / np.sqrt(
            (normal_turn * normal_turn).sum(axis=-1, keepdims=True)
        )
        arm = contact_m[:, :, None, :] - origin[:, child]  # (K, F, 2, 3)
        normal_lever = (arm * normal_turn[:, :, None]).sum(axis=-1)  # (K, F, 2 joints)
        tangent_lever = (arm * tangent_turn[:, :, None]).sum(axis=-1)
        levers = (normal_lever[..., 0], tangent_lever[..., 0], normal_lever[..., 1], tangent_lever[..., 1])
        return levers, clearance, (contact_m, normal)

    def contacts(self, angle_rad: np.ndarray, held_moment_nm: np.ndarray) -> Contacts:
        """The contact forces at ``angle_rad`` (after ``resolve`` and ``slide``) from the actuators'
        moments there, and whether they hold each object. A finger held at one point by both joints
        has the normal force of their exact balance (``slide`` keeps it inside friction); every
        other contact (object and sample point) the normal part of the least force that balances
        the moments of the stopped joints pressing through it (``statics.contact_normal_force``).
        The palm base, rigid, pushes back with whatever its touching lines need. An object is held
        where those contacts, each pushing with at most its normal force and with friction, can
        balance its weight (``statics.unbalanced_load``)."""
        world, origin, points, distance = self._geometry(angle_rad)
        touching = self._segment_clearance(distance) < TOUCHING_M
        gripped = np.zeros(NUM_JOINTS, dtype=bool)
        grips = self._finger_loads((world, origin, points, distance), held_moment_nm)
        determinate = np.isfinite(grips.normal_n)
        gripped[grips.pairs[determinate].ravel()] = True
        # A grip's contact is its skeleton's nearest point, which may lie between samples that clear
        # a round object by more than TOUCHING_M.
        touching[grips.segment[determinate], grips.obj[determinate]] = True
        # A balance that needs the object to pull (N < 0) holds nothing there.
        parts = [
            (grips.obj[determinate], grips.contact_m[determinate], grips.normal[determinate],
             np.maximum(grips.normal_n[determinate], 0.0))
        ]  # fmt: skip
        joints = np.flatnonzero(self.stopped & (held_moment_nm > 0.0) & ~gripped)
        if joints.size:
            obj, point = self._nearest(distance, joints)
            contact_m, normal, _ = self._surface(points[point], obj)
            child = JOINT_CHILD_IMU[joints]
            # The force F an object pushes back with at c turns joint j by ((c - o_j) x F) . a_j =
            # R_j . F, R_j = a_j x (c - o_j): it balances the actuators' moments, R F = -M.
            turn = cross(world[child, :, 1], contact_m - origin[child])  # (J, 3)
            moment = held_moment_nm[joints]
            _, first, group = np.unique(obj * len(points) + point, return_index=True, return_inverse=True)
            normal_n = [
                contact_normal_force(turn[group == n], -moment[group == n], normal[j], self._friction[obj[j]])
                for n, j in enumerate(first)
            ]
            parts.append((obj[first], contact_m[first], normal[first], np.array(normal_n)))
        pushing = sum(len(part[0]) for part in parts)
        palm = self._palm_contacts(points, distance)
        touching[0, palm[0]] = True  # where a palm line meets an object between its samples too
        parts.append(palm)
        obj, contact_m, normal, normal_n = (np.concatenate(column) for column in zip(*parts, strict=True))
        force = np.bincount(obj, weights=normal_n, minlength=len(self.objects))
        reacting = np.arange(len(obj)) >= pushing
        unbalanced, held = np.zeros(len(self.objects)), np.zeros(len(self.objects), dtype=bool)
        for number, scene_object in enumerate(self.objects):
            on = obj == number
            count = int(on.sum())
            weight_n = scene_object.mass_kg * STANDARD_GRAVITY_M_S2
            tolerance_n = BALANCE_TOLERANCE * weight_n + 1e-9
            on_object = ObjectContacts(
                contact_m[on] - scene_object.position_m, -normal[on], normal_n[on],
                np.full(count, scene_object.friction), reacting[on], np.full(count, CONTACT_TORSION_M),
            )  # fmt: skip
            _, unbalanced[number] = unbalanced_load(
                on_object, self._gravity_unit * weight_n, tolerance_n, torque=not scene_object.drapes
            )
            held[number] = unbalanced[number] <= tolerance_n
        return Contacts(force, touching, self.stopped.copy(), unbalanced, held, self.placed.copy())

    def _palm_contacts(
        self, points: np.ndarray, distance: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The palm base's lines touching an object, each at its point nearest it, as contacts that
        push with no force of their own: (objects, surface points, outward normals, zero normal
        forces)."""
        palm_lines = self._palm_line_starts
        near = (distance[palm_lines[:, None] + np.arange(POINTS_PER_LINE)] - self.radius_m).min(axis=1)  # (L, objects)
        line, obj = np.nonzero(near < TOUCHING_M + self._palm_half_spacing_m[:, None])
        if not line.size:
            return obj, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
        nearest = self._skeleton_nearest(points[None], [palm_lines[[k]] for k in line], obj)[0]
        contact_m, normal, clearance = self._surface(nearest, obj)
        touching = clearance < TOUCHING_M
        return obj[touching], contact_m[touching], normal[touching], np.zeros(int(touching.sum()))


@dataclass(frozen=True)
class _Grips:
    """The fingers held at one point by both joints: (proximal, distal) joint pairs (F, 2), each
    one's object, the segment touching it, normal and tangential force (F,), and contact point and
    outward normal (F, 3)."""

    pairs: np.ndarray
    obj: np.ndarray
    segment: np.ndarray
    normal_n: np.ndarray
    tangential_n: np.ndarray
    contact_m: np.ndarray
    normal: np.ndarray


def _balance(
    levers: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], held_moment_nm: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The normal and tangential force (..., F) at each grip with these ``levers`` (``_pair_levers``)
    that balance its (proximal, distal) actuators' moments (..., F, 2): levers @ (N, T) = -moment."""
    return solve_2x2(levers, (-held_moment_nm[..., 0], -held_moment_nm[..., 1]))


def _with(angle: np.ndarray, joints: np.ndarray, values: np.ndarray) -> np.ndarray:
    """A copy of ``angle`` with ``joints`` set to ``values``."""
    out = angle.copy()
    out[joints] = values
    return out
