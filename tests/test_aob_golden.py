"""The AOB model against the design's golden values (aob_model.md section 12.2, base set, 16-point GL).

The design states that a correct implementation matches every printed digit (about 1e-5 relative).
"""

import numpy as np
import pytest

from osor_actuator.chamber import ChamberBank
from osor_actuator.geometry import Bank

from .aob_sets import BASE_D, BASE_S, bank

DEG = np.pi / 180
REL = 2e-5  # every printed digit of the 6-digit values


@pytest.fixture(scope="module")
def s():
    return bank(BASE_S)


@pytest.fixture(scope="module")
def d():
    return bank(BASE_D)


def test_volumes(s):
    assert s.volume(np.zeros(1))[0] / 3 == pytest.approx(1727.95e-9, rel=REL)
    assert s.volume(np.zeros(1))[0] == pytest.approx(5183.85e-9, rel=REL)
    assert s.volume(np.array([40 * DEG]))[0] == pytest.approx(6178.52e-9, rel=REL)
    for beta_deg, expected in ((0, 1.351223e-6), (40, 1.518404e-6), (-30, 1.275210e-6)):
        assert s.volume_slope(np.array([beta_deg * DEG]))[0] == pytest.approx(expected, rel=REL)


def test_rest_volume_equals_the_exact_loft():
    g = BASE_S
    exact = g.h * (g.b1 * g.a2 + (g.b1 * (g.b2 - g.a2) + g.a2 * (g.a1 - g.b1)) / 2 + (g.a1 - g.b1) * (g.b2 - g.a2) / 3)
    assert bank().volume(np.zeros(1))[0] / g.m == pytest.approx(exact, rel=1e-12)


def test_stiffness_and_energy(s, d):
    assert s.rest_stiffness[0] == pytest.approx(0.124955, rel=REL)
    assert d.rest_stiffness[0] == pytest.approx(0.170301, rel=REL)
    assert s.energy_slope(np.array([20 * DEG]))[0] == pytest.approx(0.0505795, rel=REL)
    assert s.energy_slope(np.array([40 * DEG]))[0] == pytest.approx(0.120766, rel=REL)
    assert d.energy_slope(np.array([20 * DEG]))[0] == pytest.approx(0.0690590, rel=REL)
    assert s.energy(np.array([40 * DEG]))[0] == pytest.approx(0.037534, rel=REL)


@pytest.mark.parametrize(
    ("which", "table"),
    [
        ("s", {-30: -44.576, 10: 17.067, 20: 35.621, 40: 79.535, 60: 142.52}),
        ("d", {-30: -60.245, 10: 23.217, 20: 48.636, 40: 109.709, 60: 199.963}),
    ],
)
def test_inverse(which, table, s, d):
    chamber = {"s": s, "d": d}[which]
    for beta_deg, kpa in table.items():
        assert chamber.pressure(np.array([beta_deg * DEG]))[0] / 1e3 == pytest.approx(kpa, abs=1.5e-3)


@pytest.mark.parametrize(
    ("which", "table"),
    [
        ("s", {-50: -33.865, -25: -16.406, 25: 14.387, 50: 27.117, 75: 38.173, 100: 47.578, 120: 53.956, 140: 59.381}),
        ("d", {-50: -24.610, 25: 10.734, 50: 20.509, 100: 37.193, 140: 47.895}),
    ],
)
def test_forward(which, table, s, d):
    chamber = {"s": s, "d": d}[which]
    pressures = np.array(list(table), dtype=float)[:, None] * 1e3
    solution = chamber.solve(pressures)
    assert not solution.saturated_open.any() and not solution.saturated_closed.any()
    np.testing.assert_allclose(solution.beta_rad[:, 0] / DEG, list(table.values()), atol=1.5e-3)


def test_external_moment_and_blocked_moment(s):
    assert s.solve(np.array([100e3]), -0.03).beta_rad[0] / DEG == pytest.approx(40.29, abs=0.005)
    assert s.solve(np.array([100e3]), 0.03).beta_rad[0] / DEG == pytest.approx(53.51, abs=0.005)
    assert s.blocked_moment(100e3, np.array([30 * DEG]))[0] == pytest.approx(0.064166, rel=REL)
    assert s.blocked_moment(100e3, np.zeros(1))[0] == pytest.approx(0.135122, rel=REL)


def test_derived_geometry_and_bracket(s):
    g = s.g
    assert g.short_overhang[0] == pytest.approx(3.24e-3) and g.long_overhang[0] == pytest.approx(14.76e-3)
    assert g.slant[0] == pytest.approx(5.2031e-3, rel=1e-5)
    assert g.facet_length[0] == pytest.approx(15.1693e-3, rel=1e-5)
    assert g.corner_length[0] == pytest.approx(15.6502e-3, rel=1e-5)
    assert g.gamma0[0] / DEG == pytest.approx(84.547, abs=1e-3)
    assert g.theta0[0] / DEG == pytest.approx(26.680, abs=1e-3)
    assert g.phi_flat[0] / DEG == pytest.approx(14.082, abs=1e-3)
    assert g.phi_contact[0] / DEG == pytest.approx(-22.688, abs=1e-3)
    assert s._k[0] == pytest.approx(0.742029, rel=1e-5)
    low, high = s.bracket
    assert low[0] / DEG == pytest.approx(-168.76, abs=0.01) and high[0] / DEG == pytest.approx(84.49, abs=0.01)


def test_analytic_slopes_match_finite_differences(s, d):
    beta = np.linspace(-60, 70, 27)[:, None] * DEG
    h = 1e-7
    for chamber in (s, d):
        numeric_v = (chamber.volume(beta + h) - chamber.volume(beta - h)) / (2 * h)
        numeric_u = (chamber.energy(beta + h) - chamber.energy(beta - h)) / (2 * h)
        np.testing.assert_allclose(chamber.volume_slope(beta), numeric_v, rtol=1e-7)
        # atol: at beta = 0 the central difference straddles the tension-only switch, where U'' jumps.
        np.testing.assert_allclose(chamber.energy_slope(beta), numeric_u, rtol=1e-6, atol=1e-9)


def test_a_bank_computes_each_chamber_as_if_alone(s, d):
    both = ChamberBank(Bank.of([BASE_S, BASE_D]))
    beta = np.array([0.3, -0.2])
    assert both.pressure(beta)[0] == pytest.approx(s.pressure(beta[:1])[0], rel=1e-14)
    assert both.pressure(beta)[1] == pytest.approx(d.pressure(beta[1:])[0], rel=1e-14)
