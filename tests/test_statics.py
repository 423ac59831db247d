"""The statics of point contacts (osor_sim.statics): the least force inside friction, the batched
2x2 solve that fingers held at one point use, and whether contacts can hold an object."""

from __future__ import annotations

import numpy as np
import pytest

from osor_sim.statics import ObjectContacts, contact_normal_force, cross, solve_2x2, unbalanced_load


@pytest.mark.parametrize("tilt_deg", [0.0, 20.0, 60.0])
def test_a_contact_holding_one_joint_takes_the_least_force_inside_friction(tilt_deg):
    """One joint (axis z, contact 40 mm out along x, so its rotation moves the point along y) held
    by a surface whose normal is tilted from that motion: the least force that balances the moment
    lies along the motion, and its part along the surface is cut to friction (0.5) where the tilt
    exceeds the friction angle (27 deg). A surface the joint turns away from holds nothing."""
    radius_m, moment_nm, friction = 0.04, 0.1, 0.5
    turn = np.cross([0.0, 0.0, 1.0], [radius_m, 0.0, 0.0])[None]  # R = a x (c - o)
    tilt = np.deg2rad(tilt_deg)
    normal = np.array([np.sin(tilt), -np.cos(tilt), 0.0])  # the surface pushes back against +y
    force_n = contact_normal_force(turn, np.array([-moment_nm]), normal, friction)
    if np.tan(tilt) <= friction:
        expected = moment_nm / radius_m * np.cos(tilt)
    else:  # on the cone's edge: N (cos + friction sin) r = M
        expected = moment_nm / (radius_m * (np.cos(tilt) + friction * np.sin(tilt)))
    assert force_n == pytest.approx(expected, rel=1e-9)
    assert contact_normal_force(turn, np.array([moment_nm]), normal, friction) == 0.0


def test_the_2x2_solve_matches_numpy_and_flags_a_singular_system_with_nan(rng):
    matrix = rng.normal(size=(50, 2, 2))
    vector = rng.normal(size=(50, 2))
    matrix[0] = [[1.0, 2.0], [2.0, 4.0]]  # singular
    x, y = solve_2x2((matrix[:, 0, 0], matrix[:, 0, 1], matrix[:, 1, 0], matrix[:, 1, 1]), (vector[:, 0], vector[:, 1]))
    np.testing.assert_allclose(np.stack([x, y], axis=-1)[1:], np.linalg.solve(matrix[1:], vector[1:, :, None])[..., 0])
    assert np.isnan(x[0]) and np.isnan(y[0])


def test_cross_matches_numpy(rng):
    a, b = rng.normal(size=(2, 4, 5, 3))
    np.testing.assert_allclose(cross(a, b), np.cross(a, b), atol=1e-15)


WEIGHT_N = np.array([0.0, 0.0, -1.0])  # 1 N along -z at the object's centre
SIDES = np.array([[0.03, 0.0, 0.0], [-0.03, 0.0, 0.0]])  # a 60 mm ball's two sides along x
INWARD = -SIDES / 0.03


def _contacts(point, normal, normal_n, friction, reacting, *, torsion_m=0.0) -> ObjectContacts:
    point = np.asarray(point, float)
    count = len(point)
    return ObjectContacts(point, np.asarray(normal, float), np.asarray(normal_n, float),
                          np.broadcast_to(friction, count), np.asarray(reacting, bool),
                          np.broadcast_to(torsion_m, count))  # fmt: skip


def _unbalanced(contacts: ObjectContacts, load=WEIGHT_N) -> tuple[float, float]:
    return unbalanced_load(contacts, load, 1e-6)


@pytest.mark.parametrize("squeeze", [0.98, 1.02])
def test_a_ball_squeezed_from_two_sides_is_held_once_friction_on_both_carries_its_weight(squeeze):
    """Two opposed contacts at 0.5 friction carry up to 2 x 0.5 N: 1 N needs 1 N each (a contact
    that could push harder relaxes to its partner's force)."""
    low, high = _unbalanced(_contacts(SIDES, INWARD, [squeeze, 3.0], 0.5, [False, False]))
    if squeeze > 1.0:
        assert high <= 1e-6
    else:  # 0.02 N short, shared between the weight and pushing the stronger side harder (by d)
        least = 0.02 / np.sqrt(1.0 + 0.5**2)  # min over d of |(d, 0, 0.02 - 0.5 d)|
        assert low <= least <= high < 1.05 * least


@pytest.mark.parametrize("push_n", [1.0, 50.0])
def test_contacts_on_one_side_hold_nothing_however_hard_they_push(push_n):
    """Two contacts on one side of a ball: friction needs normal force, which pushes the ball away
    with nothing opposing it. Even the forces alone, torque aside, leave 0.78 N of the 1 N weight
    (each relaxed to 0.24 N, friction 0.8), whatever they could push with."""
    point = np.array([[0.03, 0.0, 0.01], [0.03, 0.0, -0.01]])
    low, high = _unbalanced(_contacts(point, [[-1.0, 0.0, 0.0]] * 2, [push_n, push_n], 0.8, [False, False]))
    forces_alone = np.sqrt(1.0 - 0.8**2 / (1.0 + 0.8**2))  # min over N of |(-2N, 0, 1.6 N - 1)|
    assert low <= high and high >= forces_alone - 1e-9


def test_a_rigid_contact_below_holds_any_weight_and_one_above_none():
    below, above = np.array([[0.0, 0.0, -0.03]]), np.array([[0.0, 0.0, 0.03]])
    assert _unbalanced(_contacts(below, [[0.0, 0.0, 1.0]], [0.0], 0.0, [True]), 50.0 * WEIGHT_N)[1] <= 1e-6
    assert _unbalanced(_contacts(above, [[0.0, 0.0, -1.0]], [0.0], 0.8, [True]))[0] == pytest.approx(1.0, rel=1e-6)
    assert _unbalanced(_contacts(np.zeros((0, 3)), np.zeros((0, 3)), [], 0.8, [])) == (1.0, 1.0)


@pytest.mark.parametrize(("support_m", "tips"), [((-0.01, 0.03), False), ((0.01, 0.03), True)])
def test_an_object_on_a_support_to_one_side_of_its_centre_tips_over(support_m, tips):
    """A box on two rigid points: the weight, at its centre, is balanced in torque too only where
    the points lie on both sides of it."""
    floor = np.array([[x, 0.0, -0.05] for x in support_m])
    low, high = _unbalanced(_contacts(floor, [[0.0, 0.0, 1.0]] * 2, [0.0, 0.0], 0.8, [True, True]))
    assert (high > 1e-3) if tips else (high <= 1e-6), (low, high)


@pytest.mark.parametrize(("torsion_m", "held"), [(0.0, False), (1e-3, True)])
def test_two_contacts_resist_a_turn_about_the_line_through_them_only_with_torsional_friction(torsion_m, held):
    """A 60 mm ball of 0.2 N squeezed with 5 N at two points 10 mm to one side of its centre: every
    point-contact force meets the line through them, so none resists the weight's 2 mN m about it;
    the pads' moments about their normals (up to 0.8 x 5 N x 1 mm each) do."""
    side = np.sqrt(0.03**2 - 0.01**2)
    point = np.array([[side, -0.01, 0.0], [-side, -0.01, 0.0]])
    contacts = _contacts(point, -point / 0.03, [5.0, 5.0], 0.8, [False, False], torsion_m=torsion_m)
    low, high = unbalanced_load(contacts, 0.2 * WEIGHT_N, 1e-6)
    assert (high <= 1e-6) if held else (high > 1e-3), (low, high)


def test_contacts_at_one_point_along_one_normal_count_as_one():
    """Two pads at one point push as one with their caps' sum (1.02 N: held, as in the squeeze
    test). A 0.2 kg ball a thumb pad (1.73 N) holds against the palm, which four palm lines touch
    at one point, is not held: by about 0.05 N, which the bounds bracket; counted four times, the
    rigid contact slowed the balance until it stopped with 0.66 N as its upper bound."""
    halves = _contacts(SIDES[[0, 0, 1]], INWARD[[0, 0, 1]], [0.51, 0.51, 3.0], 0.5, [False] * 3)
    assert _unbalanced(halves)[1] <= 1e-6
    pad, palm = np.array([-0.99, -0.076, -0.122]), np.array([-0.128, 0.128, -0.983])
    point = np.array([[29.7, 2.3, 3.7]] + [[3.8, -3.8, 29.5]] * 4) * 1e-3
    normal = np.array([pad / np.linalg.norm(pad)] + [palm / np.linalg.norm(palm)] * 4)
    contacts = _contacts(point, normal, [1.73, 0.0, 0.0, 0.0, 0.0], 0.8, [False] + [True] * 4, torsion_m=1e-3)
    low, high = unbalanced_load(contacts, np.array([1.906, 0.11, 0.448]), 0.0196)
    assert 0.0196 < low <= high < 0.08, (low, high)


@pytest.mark.parametrize(
    ("offset_m", "torque", "held"), [(0.0, True, True), (0.002, True, False), (0.002, False, True)]
)
def test_a_sheet_squeezed_off_line_is_held_only_if_limp(offset_m, torque, held):
    """A 0.1 mm sheet of 0.01 N, hanging in its plane, squeezed from both faces (up to 3 N): the
    squeeze friction needs, at points 2 mm apart, turns a rigid sheet with a couple that friction,
    0.05 mm from its middle, cannot balance; a limp one bends between them, and the forces alone
    balance."""
    point = np.array([[0.0, 0.0, 5e-5], [offset_m, 0.0, -5e-5]])
    normal = [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]
    contacts = _contacts(point, normal, [3.0, 3.0], 0.8, [False, False], torsion_m=1e-3)
    low, high = unbalanced_load(contacts, np.array([0.01, 0.0, 0.0]), 1e-6, torque=torque)
    assert (high <= 1e-6) if held else (low > 1e-3), (low, high)


GOLDEN_ANGLE_RAD = np.pi * (3.0 - np.sqrt(5.0))  # a Fibonacci lattice's turn from point to point
#: Directions on the unit sphere of a soft contact's (tangential force, moment / torsion_m) space,
#: and their covering radius (rad): the cone's polyhedral bounds are cut through these.
_SPHERE = np.array(
    [
        (np.sqrt(1 - z * z) * np.cos(GOLDEN_ANGLE_RAD * k), np.sqrt(1 - z * z) * np.sin(GOLDEN_ANGLE_RAD * k), z)
        for k, z in enumerate(np.linspace(-1 + 1 / 96, 1 - 1 / 96, 96))
    ]
)
_COVERING_RAD = 0.3  # measured 0.277 over 200000 random directions


def _polyhedral_feasible(contacts: ObjectContacts, load, inscribed: bool) -> bool:
    """The same balance with each friction cone replaced by a pyramid through 96 of its edges,
    inside it (or, scaled by the points' covering radius, around it), as a linear program (scipy's
    HiGHS): an independent bound on each side."""
    from scipy.optimize import linprog

    scale = 1.0 if inscribed else 1.0 / np.cos(_COVERING_RAD)
    size_m = np.linalg.norm(contacts.point_m, axis=1).max()
    lever = contacts.point_m / size_m
    columns, polygons = [], []
    for c, n in enumerate(contacts.normal):
        t1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        edge = scale * contacts.friction[c] * _SPHERE
        force = n + edge[:, :1] * t1 + edge[:, 1:2] * t2
        torque = np.cross(lever[c], force) + (edge[:, 2:] * contacts.torsion_m[c] / size_m) * n
        # A reacting load is a sum of weights >= 0 on its pyramid's edges; an actuated one lies in
        # the pyramid cut at its normal force: weights summing to at most 1 on the cut's corners.
        directions = np.concatenate([force, torque], axis=1)
        if not contacts.reacting[c]:
            polygons.append(range(len(columns), len(columns) + len(_SPHERE)))
            directions = contacts.normal_n[c] * directions
        columns += list(directions)
    rows = np.zeros((len(polygons), len(columns)))
    for row, polygon in zip(rows, polygons, strict=True):
        row[list(polygon)] = 1.0
    result = linprog(
        np.zeros(len(columns)), A_ub=rows if polygons else None, b_ub=np.ones(len(polygons)) if polygons else None,
        A_eq=np.array(columns).T, b_eq=-np.concatenate([load, np.zeros(3)]), bounds=(0.0, None),
        method="highs",
    )  # fmt: skip
    return result.status == 0


@pytest.mark.parametrize("seed", range(40))
def test_the_balance_agrees_with_a_linear_program_on_random_grasps(seed):
    """Random contacts on a ball (some rigid), random forces, friction and patches: held wherever
    the inscribed pyramids hold it, and not held wherever even the circumscribed ones do not."""
    rng = np.random.default_rng(seed)
    count = int(rng.integers(2, 6))
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    contacts = ObjectContacts(
        0.03 * direction, -direction, rng.uniform(0.2, 3.0, count), rng.uniform(0.2, 1.0, count),
        rng.random(count) < 0.3, rng.uniform(0.0, 3e-3, count),
    )  # fmt: skip
    load = np.array([0.0, 0.0, -rng.uniform(0.1, 3.0)])
    low, high = unbalanced_load(contacts, load, 1e-4)
    assert 0.0 <= low <= high
    if _polyhedral_feasible(contacts, load, inscribed=True):
        assert high <= 1e-4, (low, high)  # held
    if not _polyhedral_feasible(contacts, load, inscribed=False):
        assert high > 1e-4, (low, high)  # not held
