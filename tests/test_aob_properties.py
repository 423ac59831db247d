"""Numerical soundness of the AOB model over its whole parameter box (hypothesis) and at its edges.

Box: R 0..0.5 and the geometry across the ranges of the paper's sensitivity study, gauge pressure
-80..200 kPa, external moments +-0.05 N m, closing factors 0.5..1.5, AOB-S and AOB-D.
"""

import dataclasses

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from osor_actuator.chamber import ChamberBank
from osor_actuator.geometry import Bank, UnitParameters

from .aob_sets import BASE_S, MM, bank

MODEL = settings(max_examples=60, deadline=None)


@st.composite
def chambers(draw) -> ChamberBank:
    b2 = draw(st.floats(16, 28)) * MM
    dz = draw(st.floats(1.5, 6.0)) * MM
    kind = draw(st.sampled_from([(2, 4), (3, 6)]))
    unit = UnitParameters(
        a1=draw(st.floats(5, 13)) * MM,
        a2=b2 - 2 * dz,
        b1=draw(st.floats(17, 29)) * MM,
        b2=b2,
        h=draw(st.floats(5, 9)) * MM,
        t=draw(st.floats(0.6, 1.2)) * MM,
        R=draw(st.floats(0.0, 0.5)),
        m=draw(st.integers(1, 5)),
        E=12.8e6,
        n=0.23,
        z_walls=kind[0],
        corner_creases=kind[1],
    )
    assume(not unit.domain_errors())
    return ChamberBank(Bank.of([unit]), closing_factor=draw(st.floats(0.5, 1.5)))


PRESSURES = np.linspace(-80e3, 200e3, 29)[:, None]


@MODEL
@given(chambers(), st.floats(-0.05, 0.05))
def test_forward_is_finite_strictly_monotone_and_inverted_exactly(chamber, moment):
    solution = chamber.solve(PRESSURES, moment)
    beta = solution.beta_rad[:, 0]
    assert np.all(np.isfinite(beta))
    free = ~(solution.saturated_open | solution.saturated_closed)[:, 0]
    assert np.all(np.diff(beta[free]) > 0)
    recovered = chamber.pressure(solution.beta_rad, moment)[:, 0]
    p = PRESSURES[:, 0]
    assert np.all(np.abs(recovered[free] - p[free]) <= 1e-9 * np.maximum(np.abs(p[free]), 1e3))


@MODEL
@given(chambers())
def test_saturation_is_flagged_never_silent(chamber):
    low, high = chamber.bracket
    p_high = chamber.pressure(high)[0]
    p_low = chamber.pressure(low)[0]
    assert np.isfinite(p_high) and np.isfinite(p_low) and p_low < 0 < p_high
    beyond = chamber.solve(np.array([[p_high * 1.01 + 1e3], [p_low * 1.01 - 1e3]]))
    assert beyond.saturated_open[0, 0] and beyond.beta_rad[0, 0] == high[0]
    assert beyond.saturated_closed[1, 0] and beyond.beta_rad[1, 0] == low[0]
    inside = chamber.solve(np.array([[0.5 * p_high], [0.5 * p_low]]))
    assert not inside.saturated_open.any() and not inside.saturated_closed.any()


@MODEL
@given(chambers())
def test_continuous_across_rest_and_the_tension_only_switch(chamber):
    # At beta = 0 the closing factor and the tension-only facet stretch both switch on.
    assert chamber.pressure(np.zeros(1))[0] == 0.0
    tiny = np.array([1e-12, 1e-9, 1e-6, 1e-4])[:, None]
    above, below = chamber.pressure(tiny)[:, 0], chamber.pressure(-tiny)[:, 0]
    assert np.all(above > 0) and np.all(below < 0)
    assert np.all(np.abs(above) < 1e7 * tiny[:, 0]) and np.all(np.abs(below) < 1e7 * tiny[:, 0])


def test_beta_to_zero_has_no_cancellation():
    chamber = bank()
    betas = np.geomspace(1e-14, 1e-2, 25)[:, None]
    ratio = chamber.pressure(betas)[:, 0] / betas[:, 0]  # dp/dbeta at rest, should be flat
    assert np.all(np.isfinite(ratio))
    np.testing.assert_allclose(ratio[:10], ratio[0], rtol=1e-6)


def test_r_to_zero_the_yoshimura_limit_stays_sound():
    for r in (0.0, 1e-12, 1e-6):
        chamber = bank(dataclasses.replace(BASE_S, R=r))
        solution = chamber.solve(PRESSURES)
        assert np.all(np.isfinite(solution.beta_rad))
        assert np.all(np.diff(solution.beta_rad[:, 0]) > 0)
    # The design notes this 1-DOF model still predicts ~40 deg at 100 kPa for R = 0.
    beta = bank(dataclasses.replace(BASE_S, R=0.0)).solve(np.array([100e3])).beta_rad[0]
    assert np.rad2deg(beta) == np.clip(np.rad2deg(beta), 38, 42)


def test_flat_wall_limit_is_finite_and_far_above_the_operating_range():
    chamber = bank()
    _, high = chamber.bracket
    near = high[0] - np.geomspace(1e-3, 1e-12, 10)
    p = chamber.pressure(near[:, None])[:, 0]
    assert np.all(np.isfinite(p)) and np.all(np.diff(p) > 0)
    assert p[-1] / 1e3 == np.clip(p[-1] / 1e3, 800, 850)  # design: P(beta_hi) about 826 kPa


def test_deep_vacuum_with_soft_closing_stays_finite():
    for factor in (0.58, 0.9, 1.315):
        chamber = bank(closing_factor=factor)
        solution = chamber.solve(np.array([[-80e3], [-50e3]]))
        assert np.all(np.isfinite(solution.beta_rad)) and not solution.saturated_closed.any()
        assert solution.beta_rad[0, 0] < solution.beta_rad[1, 0] < 0
