"""Objects in front of the simulated hand: joints stop at their surfaces and press with their
actuators' moments; objects the hand cannot reach change nothing; bad objects are refused."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from osor_actuator.blocked import finger_blocked_force
from osor_actuator.hand import HandModel
from osor_config import ConfigError, ConfigNode
from osor_config.scenes import Scene
from osor_kinematics.rotations import rot_y, rotation_between
from osor_msgs_py.layout import FINGERS, IMU_NAMES, JOINT_CHILD_IMU, JOINT_PARENT_IMU, NUM_CHAMBERS, joint_index
from osor_sim.contact import TOUCHING_M, HandContact
from osor_sim.objects import SceneObject, load_objects
from osor_sim.plant import build_plant
from osor_sim.settings import SimSettings, load_sim_settings

MIDDLE = [joint_index("middle_proximal"), joint_index("middle_distal")]
#: A 60 mm ball under the palm, within reach of the middle finger's tip only when it closes hard.
BALL = SceneObject("ball", "sphere", np.full(3, 0.03), np.array([0.040, -0.005, -0.050]), np.eye(3), 0.1, 0.8)


def _close_middle_finger(plant, fill_s: float, hold_s: float = 1.5, dt_s: float = 1e-3) -> list[float]:
    """Fill the middle finger's two lines for ``fill_s``, then hold; the smallest clearance of the
    finger's segments to the scene's objects after each step (none: empty)."""
    fill, closed = np.zeros(NUM_CHAMBERS, dtype=bool), np.zeros(NUM_CHAMBERS, dtype=bool)
    fill[MIDDLE] = True
    clearances = []
    segments = [IMU_NAMES.index("middle_proximal"), IMU_NAMES.index("middle_distal")]
    for step in range(round((fill_s + hold_s) / dt_s)):
        plant.step(dt_s, fill if step * dt_s < fill_s else closed, closed)
        if plant.contact is not None:
            clearances.append(float(plant.contact.clearance_m(plant.angle_rad)[segments].min()))
    return clearances


def _plant(kinematics, objects: tuple[SceneObject, ...]):
    return build_plant(dataclasses.replace(SimSettings(seed=5), objects=objects), kinematics)


def test_an_object_out_of_the_hands_reach_changes_nothing(kinematics):
    far = dataclasses.replace(BALL, position_m=np.array([0.0, 0.0, -0.4]))
    free, beside = _plant(kinematics, ()), _plant(kinematics, (far,))
    _close_middle_finger(free, 0.2)
    _close_middle_finger(beside, 0.2)
    np.testing.assert_array_equal(beside.angle_rad, free.angle_rad)
    assert beside.contacts().force_n.tolist() == [0.0]


def test_a_finger_closing_on_a_ball_stops_at_its_surface_presses_on_it_and_comes_to_rest(kinematics):
    free, held = _plant(kinematics, ()), _plant(kinematics, (BALL,))
    _close_middle_finger(free, 0.45)
    clearances = _close_middle_finger(held, 0.45)
    assert min(clearances) >= 0.0  # never inside the ball
    assert clearances[-1] < 1e-4  # and on its surface once closed
    assert np.rad2deg(free.angle_rad[MIDDLE[0]] - held.angle_rad[MIDDLE[0]]) > 2.0  # held back by the ball
    others = np.setdiff1d(np.arange(NUM_CHAMBERS), MIDDLE)
    np.testing.assert_array_equal(held.angle_rad[others], free.angle_rad[others])
    assert held.settled  # held still against the ball: nothing left to integrate
    contacts = held.contacts()
    assert contacts.stopped[MIDDLE[0]]
    assert contacts.touching[IMU_NAMES.index("middle_distal"), 0]
    assert 0.5 < contacts.force_n[0] < 6.3  # the paper's finger force at 140 kPa bounds it
    # Alone, the finger pushes the ball away from it: nothing opposes that push, so the hand holds
    # no ball there, whatever friction times its force adds up to. Most of the weight is left (all
    # of it, were the finger to let go).
    weight_n = BALL.mass_kg * 9.80665
    assert BALL.friction * contacts.force_n[0] > weight_n
    assert not contacts.held[0]
    assert 0.5 * weight_n < contacts.unbalanced_n[0] <= weight_n

    harder = _plant(kinematics, (BALL,))
    _close_middle_finger(harder, 0.7)  # a higher pressure behind the same contact
    assert (harder.pressure_pa[MIDDLE] > held.pressure_pa[MIDDLE]).all()
    assert harder.contacts().force_n[0] > contacts.force_n[0]
    light = _plant(kinematics, (dataclasses.replace(BALL, mass_kg=0.01),))
    _close_middle_finger(light, 0.45)
    assert not light.contacts().held[0]  # a ping-pong ball: friction on the push is 12 times its weight, yet not held


@pytest.mark.parametrize(("roll_deg", "held"), [(0.0, False), (180.0, True)])
def test_a_ball_touching_the_palm_rests_in_it_only_when_the_palm_faces_up(kinematics, roll_deg, held):
    """Nothing presses the ball; the rigid palm base touches it from above. Mounted palm down (as
    sim.yaml ships) the palm cannot carry it: all its weight is left. A scene that turns the hand
    over (``mounting_yaw_pitch_roll_deg``) has the ball rest in the palm: the same contact, in the
    palm base frame, now pushes against gravity."""
    below_line = np.array([0.054, 0.003, -0.02705])  # under a sample of the line to the middle knuckle
    ball = SceneObject("ball", "sphere", np.full(3, 0.018), below_line, np.eye(3), 0.05, 0.8)
    turned = Scene("turned", "the hand turned", tuple(range(NUM_CHAMBERS)), None, {},
                   {"mounting_yaw_pitch_roll_deg": [0.0, 0.0, roll_deg]})  # fmt: skip
    plant = build_plant(dataclasses.replace(load_sim_settings(scene=turned), objects=(ball,)), kinematics)
    contacts = plant.contacts()
    assert contacts.touching[0, 0] and contacts.force_n[0] == 0.0
    assert contacts.held[0] == held
    if not held:
        assert contacts.unbalanced_n[0] == pytest.approx(ball.mass_kg * 9.80665, rel=1e-6)


def test_an_object_waiting_for_room_is_placed_once_the_hand_opens_and_then_stops_it(kinematics):
    """A ball where the resting thumb lies: not there (nothing touches or stops on it) until vacuum
    has straightened the thumb out of its way; from then on the thumb, closing again, meets it and
    never enters it."""
    thumb = [joint_index("thumb_proximal"), joint_index("thumb_distal")]
    rest_tip = kinematics.fingertip_pads(_plant(kinematics, ()).angle_rad)[0][FINGERS.index("thumb")]
    ball = SceneObject("ball", "sphere", np.full(3, 0.01), rest_tip - np.array([0.0, 0.0, 0.002]), np.eye(3), 0.01, 0.8,
                       placed_when_clear=True)  # fmt: skip
    plant = _plant(kinematics, (ball,))
    assert plant.contact.clearance_m(plant.angle_rad).min() == np.inf  # inside the thumb, and not there
    assert not plant.contacts().placed[0] and not plant.contacts().touching.any()
    valves = np.zeros((2, NUM_CHAMBERS), dtype=bool)
    valves[1, thumb] = True  # exhaust toward the vacuum line
    for _ in range(1500):
        plant.step(1e-3, valves[0], valves[1])
    assert plant.contacts().placed[0]
    valves[:] = False
    valves[0, thumb] = True  # fill: the thumb closes on the ball it left room for
    stopped, clearance_m = [], []
    for _ in range(300):
        plant.step(1e-3, valves[0], valves[1])
        stopped.append(plant.contact.stopped[thumb].all())
        clearance_m.append(plant.contact.clearance_m(plant.angle_rad).min())
    assert any(stopped)
    assert min(clearance_m) >= 0.0


def test_a_waiting_object_is_placed_at_the_first_step_that_leaves_it_room(kinematics, hand_model):
    """Between checks the hand only has to move as far as the overlap left, yet the object is
    placed at the very step where no segment overlaps it any more."""
    rest = hand_model.rest_angle_rad
    tip = kinematics.fingertip_pads(rest)[0][FINGERS.index("thumb")]
    ball = SceneObject("ball", "sphere", np.full(3, 0.01), tip, np.eye(3), 0.01, 0.8, placed_when_clear=True)
    waiting, always_there = (
        HandContact(kinematics, (ball,)),
        HandContact(kinematics, (dataclasses.replace(ball, placed_when_clear=False),)),
    )
    opened = rest.copy()
    opened[[joint_index("thumb_proximal"), joint_index("thumb_distal")]] = np.deg2rad([0.0, -15.0])
    path = rest + np.linspace(0.0, 1.0, 400)[:, None] * (opened - rest)
    first_clear = int(np.argmax(always_there.clearance_m(path).min(axis=(1, 2)) >= 0.0))
    placed = []
    for angle in path:
        waiting.place_waiting(angle)
        placed.append(bool(waiting.placed[0]))
    assert first_clear > 0 and placed.index(True) == first_clear


def test_an_object_waiting_for_room_may_not_overlap_the_palm_base(kinematics, hand_model):
    """The palm base never moves: an object inside it would wait for ever, so it is refused; one
    inside a resting finger is not (the finger can move out of its way)."""
    in_palm = SceneObject("slab", "box", np.full(3, 0.005), np.array([0.04, 0.0, -0.005]), np.eye(3), 0.01, 0.8,
                          placed_when_clear=True)  # fmt: skip
    with pytest.raises(ConfigError, match="slab: overlaps the palm_base segment"):
        HandContact(kinematics, (in_palm,)).check_clear(hand_model.rest_angle_rad)
    tip = kinematics.fingertip_pads(hand_model.rest_angle_rad)[0][FINGERS.index("middle")]
    in_finger = dataclasses.replace(in_palm, position_m=tip)
    HandContact(kinematics, (in_finger,)).check_clear(hand_model.rest_angle_rad)
    with pytest.raises(ConfigError, match="slab: overlaps the middle_distal segment"):
        HandContact(kinematics, (dataclasses.replace(in_finger, placed_when_clear=False),)).check_clear(
            hand_model.rest_angle_rad
        )


#: A fingertip's force on a plate of each friction coefficient, as fractions of the model's
#: blocked force (a frictionless sensor): all of it without friction, less where friction holds.
PLATE_FORCE_BOUNDS = {0.0: (0.98, 1.02), 0.5: (0.8, 1.0)}


@pytest.mark.parametrize("friction", sorted(PLATE_FORCE_BOUNDS))
@pytest.mark.parametrize("pressure_kpa", [60.0, 140.0])
@pytest.mark.parametrize("finger", FINGERS)
def test_a_fingertip_pressed_on_a_plate_gives_the_models_blocked_force(
    kinematics, hand_model, finger, pressure_kpa, friction
):
    """The paper's force test (Fig. 8c) on the contact model: each fingertip at rest against a
    plate normal to its free motion, both chambers at the same pressure, against the AOB model's
    blocked-force protocol (osor_actuator.blocked: a frictionless sensor, the finger free to
    re-pose) on the same finger geometry. On a frictionless plate the finger slides to exactly that
    pose and force; with friction it stops sliding where friction holds it, and presses less. The
    other fingers are held open by vacuum, out of the plate's way (at rest the ring's tip lies
    against the index's and the pinky's behind the middle's, crossed over by the left palm's rest
    fold, and segments do not collide)."""
    digit = FINGERS.index(finger)
    chambers = [joint_index(f"{finger}_proximal"), joint_index(f"{finger}_distal")]
    others_open = np.full(NUM_CHAMBERS, -50e3)
    others_open[[*chambers, joint_index("left_palm"), joint_index("right_palm")]] = 0.0
    rest = hand_model.equilibrium(others_open).angle_rad  # the finger and the palm at rest
    world = kinematics.segment_orientations(rest)
    origins = kinematics.segment_origins(world)
    tip = kinematics.fingertip_positions(rest)[digit]
    proximal, distal = IMU_NAMES.index(f"{finger}_proximal"), IMU_NAMES.index(f"{finger}_distal")
    links = dataclasses.replace(
        hand_model.finger,
        proximal_link_m=float(np.linalg.norm(origins[distal] - origins[proximal])),
        distal_link_m=float(np.linalg.norm(tip - origins[distal])),
    )
    model = HandModel(
        hand_model.proximal, hand_model.distal, hand_model.palm,
        finger=links, rest_angle_rad=hand_model.rest_angle_rad, palm_contact_lever_m=hand_model.palm_contact_lever_m,
    )  # fmt: skip
    pressure = others_open.copy()
    pressure[chambers] = pressure_kpa * 1e3
    expected = finger_blocked_force(model, digit, pressure_kpa * 1e3, pressure_kpa * 1e3, tuple(rest[chambers]))
    # The model's plane is the finger's x-z at a straight proximal joint.
    flexion_plane = world[proximal] @ rot_y(-rest[chambers[0]])
    normal = flexion_plane @ np.array([expected.normal[0], 0.0, expected.normal[1]])
    # The plate reaches, in the finger's plane, from where the tip starts to where the protocol's
    # frictionless sensor lets it slide, and a little beyond.
    hinge = world[proximal][:, 1]
    along = np.cross(hinge, normal)
    blocked = rest.copy()
    blocked[chambers] += expected.beta_rad
    slide_m = float((kinematics.fingertip_positions(blocked)[digit] - tip) @ along)
    plate = SceneObject(
        "plate", "box", np.array([abs(slide_m) / 2 + 0.003, 0.004, 0.001]),
        tip + along * slide_m / 2 + normal * (kinematics.segment_radius_m + 0.0011),
        np.column_stack([along, hinge, normal]), 0.0, friction,
    )  # fmt: skip
    contact = HandContact(kinematics, (plate,))
    contact.check_clear(rest)
    target, angle = model.equilibrium(pressure).angle_rad, rest.copy()
    for _ in range(600):  # the plant's first-order approach, 1-ms steps: 12 time constants
        angle = contact.resolve(angle, angle + (1.0 - np.exp(-1e-3 / 0.05)) * (target - angle))
        angle = contact.slide(angle, lambda poses: model.held_moments_nm(pressure, poses))
    contacts = contact.contacts(angle, model.held_moments_nm(pressure, angle))
    assert contact.stopped[chambers].all() and contacts.touching[distal, 0]
    if friction == 0.0:  # slid to the protocol's pose
        np.testing.assert_allclose(angle[chambers], blocked[chambers], atol=np.deg2rad(0.2))
    low, high = PLATE_FORCE_BOUNDS[friction]
    assert low * expected.force_n <= contacts.force_n[0] <= high * expected.force_n, (
        contacts.force_n[0], expected.force_n
    )  # fmt: skip


def test_an_object_inside_the_resting_hand_is_refused_naming_both(kinematics):
    inside = dataclasses.replace(BALL, name="bottle", position_m=np.array([0.11, 0.0, -0.05]))
    with pytest.raises(ConfigError, match=r"object bottle: overlaps the \w+ segment of the resting hand"):
        _plant(kinematics, (inside,))


@pytest.mark.parametrize(
    ("entry", "problem"),
    [
        ({"shape": "cone"}, "shape: 'cone' is not one of sphere, cylinder, box, sheet"),
        ({"shape": "box", "size_mm": [10, 0, 5]}, "size_mm: sizes must be positive"),
        ({"shape": "sheet", "size_mm": [40, 40, 0.1]}, "size_mm: expected 2 numbers"),
        ({"shape": "sheet", "size_mm": [40, 40], "thickness_mm": 5}, "thickness_mm"),
        ({"shape": "sphere", "diameter_mm": 60}, "position_mm: missing"),
        ({"shape": "cylinder", "diameter_mm": 85, "position_mm": [0, 0, -60]}, "length_mm: missing"),
        (
            {
                "shape": "sphere",
                "diameter_mm": 60,
                "position_mm": [0, 0, -60],
                "mass_kg": 1,
                "friction": 1,
                "colour": 1,
            },
            "colour: unknown key",
        ),
    ],
)
def test_a_bad_object_is_refused_with_its_key(entry, problem):
    with pytest.raises(ConfigError, match=problem):
        load_objects(ConfigNode({"objects": [entry]}, "sim.yaml", "contact"))


def test_signed_distances_of_each_shape():
    box = SceneObject("sheet", "box", np.array([0.02, 0.03, 0.0001]), np.zeros(3), np.eye(3), 0.01, 0.5)
    can = SceneObject("beaker", "cylinder", np.array([0.04, 0.04, 0.05]), np.zeros(3), np.eye(3), 0.3, 0.5)
    points = np.array([[0.0, 0.0, 0.01], [0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.0, 0.0, 0.06]])
    np.testing.assert_allclose(box.signed_distance_m(points[:2]), [0.0099, -0.0001])
    np.testing.assert_allclose(can.signed_distance_m(points[1:]), [-0.04, 0.01, 0.01])
    np.testing.assert_allclose(BALL.signed_distance_m(BALL.position_m + np.array([0.0, 0.0, 0.05])), 0.02)


def _plate_before_the_tip(kinematics, rest_rad: np.ndarray, finger: str) -> SceneObject:
    """A small plate just beyond ``finger``'s resting tip, square to the way the tip flexes."""
    digit = FINGERS.index(finger)
    tip = kinematics.fingertip_positions(rest_rad)[digit]
    flexed = rest_rad.copy()
    flexed[[joint_index(f"{finger}_proximal"), joint_index(f"{finger}_distal")]] += 1e-3
    path = kinematics.fingertip_positions(flexed)[digit] - tip
    path /= np.linalg.norm(path)
    return SceneObject(
        finger, "box", np.array([0.004, 0.004, 0.001]), tip + path * (kinematics.segment_radius_m + 0.0011),
        rotation_between(np.array([0.0, 0.0, 1.0]), path), 0.0, 0.5,
    )  # fmt: skip


def test_a_feather_light_plate_pushed_by_one_fingertip_is_not_carried(kinematics):
    """However light, an object one fingertip pushes sideways falls: what is left unbalanced is
    compared with its weight, not with the newtons the finger presses with."""
    free = _plant(kinematics, ())
    plate = dataclasses.replace(
        _plate_before_the_tip(kinematics, free.angle_rad, "index"), half_extent_m=np.array([0.01, 0.01, 0.001]),
        mass_kg=1e-5,
    )  # fmt: skip
    plant = _plant(kinematics, (plate,))
    fill, closed = np.zeros(NUM_CHAMBERS, dtype=bool), np.zeros(NUM_CHAMBERS, dtype=bool)
    fill[[joint_index("index_proximal"), joint_index("index_distal")]] = True
    for step in range(800):
        plant.step(1e-3, fill if step < 300 else closed, closed)
    contacts = plant.contacts()
    assert contacts.force_n[0] > 1.0  # pressing newtons on a tenth of a millinewton
    assert not contacts.held[0]
    assert contacts.unbalanced_n[0] > 0.5 * plate.mass_kg * 9.80665


def test_a_joint_held_back_by_its_childs_contact_moves_on_once_the_child_leaves(kinematics, hand_model):
    """The middle and index fingertips stop on plates; then the middle's distal joint opens (off
    its plate) while its proximal joint still pushes, and the index keeps pressing: the middle's
    proximal joint is no longer held back, and flexes on until the finger touches again."""
    rest = hand_model.rest_angle_rad
    contact = HandContact(kinematics, tuple(_plate_before_the_tip(kinematics, rest, f) for f in ("middle", "index")))
    contact.check_clear(rest)
    proximal, distal = MIDDLE
    index = [joint_index("index_proximal"), joint_index("index_distal")]
    segment = IMU_NAMES.index("middle_distal")

    def approach(angle, target):
        for _ in range(1500):  # the plant's first-order approach, 1-ms steps
            angle = contact.resolve(angle, angle + (1.0 - np.exp(-1e-3 / 0.05)) * (target - angle))
        return angle

    target = rest.copy()
    target[MIDDLE + index] += np.deg2rad(20.0)
    pressed = approach(rest.copy(), target)
    assert contact.stopped[MIDDLE + index].all() and contact.clearance_m(pressed)[segment, 0] < TOUCHING_M
    target[distal] = rest[distal] - np.deg2rad(20.0)
    moved_on = approach(pressed, target)
    assert moved_on[proximal] > pressed[proximal] + np.deg2rad(5.0)  # it did not stay where it was held
    assert contact.stopped[proximal] and contact.clearance_m(moved_on)[segment, 0] < TOUCHING_M


def test_random_balls_and_valves_never_let_a_finger_into_an_object_or_outside_friction(kinematics):
    """Stress: balls of random size, place and friction within the fingers' reach, each under random
    valve patterns for 1.5 s: the joints stay finite and never carry a segment into the ball, every
    force is finite and pushes, and every finger held at one point by both joints either sits
    inside the friction cone or is sliding (a long slide takes a few steps)."""
    rng = np.random.default_rng(2024)
    cases, pressed = 0, 0
    while cases < 12:
        friction = float(rng.choice([0.0, 0.3, 0.8, 1.5]))
        ball = SceneObject(
            "ball", "sphere", np.full(3, rng.uniform(0.015, 0.045)),
            rng.uniform([0.03, -0.04, -0.09], [0.12, 0.05, -0.03]), np.eye(3), 0.1, friction,
        )  # fmt: skip
        try:
            plant = build_plant(dataclasses.replace(SimSettings(seed=cases), objects=(ball,)), kinematics)
        except ConfigError:  # it overlaps the resting hand
            continue
        cases += 1
        gripped = False
        for step in range(1500):
            if step % 200 == 0:
                fill = rng.random(NUM_CHAMBERS) < 0.5
                exhaust = ~fill & (rng.random(NUM_CHAMBERS) < 0.5)
            plant.step(1e-3, fill, exhaust)
            if step % 10:
                continue
            assert np.isfinite(plant.angle_rad).all()
            assert plant.contact.clearance_m(plant.angle_rad).min() >= 0.0
            force_n = plant.contacts().force_n
            assert np.isfinite(force_n).all() and (force_n >= 0.0).all()
            pairs, normal_n, tangential_n = plant.contact.finger_loads(plant.angle_rad, plant.held_moments_nm())
            sticking = (normal_n > 0.0) & (plant.velocity_rad_s[pairs] == 0.0).all(axis=1)
            assert (np.abs(tangential_n[sticking]) <= friction * normal_n[sticking] * (1.0 + 1e-4) + 1e-9).all()
            gripped |= bool(sticking.any())
        pressed += gripped
    assert pressed >= 4  # the stress reached fingers pressed on balls, not only free fingers


@pytest.mark.parametrize("pressure_kpa", [60.0, 140.0])
@pytest.mark.parametrize("palm", ["left_palm", "right_palm"])
def test_a_palm_pressed_on_a_plate_gives_the_models_palm_force(kinematics, hand_model, palm, pressure_kpa):
    """The paper's palm force test on the contact model: a palm folds a resting finger it carries
    onto a small plate just beyond that finger's tip (the tip farthest from the palm's hinge with
    room for a plate), square to the tip's motion. It presses with the AOB model's palm blocked
    force (``palm_blocked_force_n``, at ``palm_contact_lever_m``) carried over to the tip's lever,
    a little less as the palm gives a fraction of a degree before it stops."""
    joint = joint_index(palm)
    rest = hand_model.rest_angle_rad
    segment = JOINT_CHILD_IMU[joint]
    world = kinematics.segment_orientations(rest)
    hinge, axis = kinematics.segment_origins(world)[segment], world[segment][:, 1]
    carried = [f for f in FINGERS if JOINT_PARENT_IMU[joint_index(f"{f}_proximal")] == segment]
    points = kinematics.fingertip_positions(rest)[[FINGERS.index(f) for f in carried]]
    motion = np.cross(axis, points - hinge)  # each tip's motion per radian of the palm
    for order in np.argsort(-np.linalg.norm(motion, axis=1)):
        lever_m = float(np.linalg.norm(motion[order]))
        toward = motion[order] / lever_m
        plate = SceneObject(
            "plate", "box", np.array([0.004, 0.004, 0.001]),
            points[order] + toward * (kinematics.segment_radius_m + 0.0011),
            np.column_stack([np.cross(axis, toward), axis, toward]), 0.0, 0.5,
        )  # fmt: skip
        contact = HandContact(kinematics, (plate,))
        if (contact.clearance_m(rest) >= 0.0).all():
            break
    pressure = np.zeros(NUM_CHAMBERS)
    pressure[joint] = pressure_kpa * 1e3
    target, angle = hand_model.equilibrium(pressure).angle_rad, rest.copy()
    for _ in range(600):  # the plant's first-order approach, 1-ms steps
        angle = contact.resolve(angle, angle + (1.0 - np.exp(-1e-3 / 0.05)) * (target - angle))
    palms = [joint_index("left_palm"), joint_index("right_palm")]
    expected = hand_model.palm_blocked_force_n(pressure[palms])[palms.index(joint)]
    expected *= hand_model.palm_contact_lever_m / lever_m
    force_n = contact.contacts(angle, hand_model.held_moments_nm(pressure, angle)).force_n[0]
    assert contact.stopped[joint]
    assert 0.8 * expected <= force_n <= expected, (force_n, expected)
