"""The statics of a point contact (osor_sim.statics): the least force inside friction, and the
batched 2x2 solve that fingers held at one point use."""

from __future__ import annotations

import numpy as np
import pytest

from osor_sim.statics import contact_normal_force, cross, solve_2x2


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
