"""The model at the edges of its inputs: geometries the configuration accepts, non-finite values,
targets no pressure holds. Each answer is a clear error or a flagged value, never NaN or a wrong
branch."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from osor_actuator import FastHand, load_fast_path_settings, load_hysteresis
from osor_actuator.chamber import ChamberBank
from osor_actuator.geometry import Bank, ModelDomainError, UnitParameters
from osor_actuator.hand import DISTAL, PROXIMAL
from osor_gestures.library import Gesture
from osor_gestures.planner import plan_gesture
from osor_msgs_py.layout import joint_index

from .aob_sets import MM


@st.composite
def accepted_units(draw) -> UnitParameters:
    """Unit geometries the configuration accepts (``UnitParameters.domain_errors`` empty), far
    beyond the paper's sensitivity study: many of these have P(beta) peaking or dipping."""
    a1, a2, t = draw(st.floats(2, 15)) * MM, draw(st.floats(5, 40)) * MM, draw(st.floats(0.3, 2.0)) * MM
    return UnitParameters(
        a1=a1,
        a2=a2,
        b1=a1 + draw(st.floats(1, 35)) * MM,  # X walls bulge out
        b2=a2 + 2 * draw(st.floats(0.01, 10)) * MM,  # Z walls fold in
        h=2 * t + draw(st.floats(0.5, 12)) * MM,  # room for the closing contact
        t=t,
        R=draw(st.floats(0.0, 0.5)),
        m=draw(st.integers(1, 5)),
        E=5e6,
        n=1.0,
        z_walls=2,
        corner_creases=4,
    )


@settings(max_examples=15, deadline=None)
@given(st.lists(accepted_units().filter(lambda u: not u.domain_errors()), min_size=8, max_size=8))
def test_every_accepted_geometry_has_one_equilibrium_per_pressure_and_flags_the_rest(units):
    """... or is refused when it is built, naming the chamber, if the model breaks down for it."""
    try:
        bank = ChamberBank(Bank.of(units))
    except ModelDomainError as error:
        chamber = int(str(error).split()[1].rstrip(":"))
        with pytest.raises(ModelDomainError, match="not finite"):
            ChamberBank(Bank.of([units[chamber]]))  # that chamber alone
        return
    low, high = bank.bracket
    beta = np.clip(low + (high - low) * np.linspace(0.0, 1.0, 3001)[:, None], low, high)  # ends: no rounding out
    pressure = bank.pressure(beta)
    assert (np.diff(pressure, axis=0) > 0).all()  # strictly monotone: one angle per pressure
    # Angles across the bracket, solved back from their pressures: the one root, found where it is
    # well conditioned (in angle where P is steep, in pressure where P is flat).
    held = beta[150:-150:300]
    solved = bank.solve(bank.pressure(held)).beta_rad
    in_angle = np.abs(solved - held) <= 1e-9
    in_pressure = np.abs(bank.pressure(solved) - bank.pressure(held)) <= 1e-6 * np.abs(bank.pressure(held)) + 1e-3
    assert (in_angle | in_pressure).all()
    beyond = bank.solve(np.broadcast_to(pressure[-1] * 1.001 + 10e3, (1, 8)))
    assert beyond.saturated_open.all() and np.allclose(beyond.beta_rad, high)


def test_non_finite_pressures_and_angles_are_errors_naming_the_chamber(hand_model):
    pressure = np.full(12, 50e3)
    pressure[joint_index("ring_distal")] = np.nan
    with pytest.raises(ValueError, match="pressure is not finite for ring_distal"):
        hand_model.equilibrium(pressure)
    angles = hand_model.rest_angle_rad.copy()
    angles[joint_index("thumb_proximal")] = np.inf
    with pytest.raises(ValueError, match="angle is not finite for thumb_proximal"):
        hand_model.pressures_for(angles)
    with pytest.raises(ValueError, match="expected 12 pressure values"):
        hand_model.equilibrium(np.zeros(13))


def test_the_fast_path_takes_exactly_twelve_finite_pressures(hand_model):
    table = load_fast_path_settings()
    fast = FastHand(hand_model, table.low_pa, table.high_pa, 201)
    for bad in (np.zeros(13), np.zeros(11), np.where(np.arange(12) == 4, np.nan, 0.0)):
        with pytest.raises(ValueError, match="12 finite chamber pressures"):
            fast.angles(bad)


@pytest.mark.parametrize(("proximal_deg", "distal_deg"), [(150.0, 150.0), (131.0, 131.0), (80.0, 150.0)])
def test_targets_past_the_coupled_inverse_plan_the_limit_never_nan(hand_model, proximal_deg, distal_deg):
    """Both joints of a finger beyond about 129.5 deg made the coupled inverse return NaN. The
    inverse now says +inf; the plan holds the distal chamber at the limit and solves the proximal
    one for it, so a proximal target within reach is still met."""
    target = np.full(12, np.nan)
    target[PROXIMAL[0]], target[DISTAL[0]] = np.deg2rad(proximal_deg), np.deg2rad(distal_deg)
    resolved = np.where(np.isnan(target), hand_model.rest_angle_rad, target)
    assert not np.isnan(hand_model.pressures_for(resolved)).any()
    plan = plan_gesture(Gesture("far", "", target), hand_model)
    assert np.isfinite(plan.pressure_pa).all()
    assert plan.pressure_pa[DISTAL[0]] == pytest.approx(140e3)
    reached = hand_model.equilibrium(plan.pressure_pa).angle_rad
    if proximal_deg < 90.0:  # within the proximal joint's reach at the distal chamber's limit
        assert np.rad2deg(reached[PROXIMAL[0]]) == pytest.approx(proximal_deg, abs=1e-3)
        assert plan.unreachable == ("pinky_distal",)
    else:
        assert plan.pressure_pa[PROXIMAL[0]] == pytest.approx(140e3)
        assert set(plan.unreachable) == {"pinky_proximal", "pinky_distal"}


def test_a_missing_pressure_sample_leaves_the_hysteresis_memory_as_it_was():
    pressures = np.array([[60e3] * 12, [20e3] * 12, [45e3] * 12, [30e3] * 12])
    gap = pressures.copy()
    gap[1, 3] = np.nan
    skipped = load_hysteresis()
    expected = [skipped.update(row) for row in np.delete(pressures, 1, axis=0)]
    with_gap = load_hysteresis()
    outputs = [with_gap.update(row) for row in gap]
    assert np.isnan(outputs[1][3]) and np.isfinite(np.delete(outputs[1], 3)).all()
    np.testing.assert_allclose(outputs[-1][3], expected[-1][3])  # the gap changed nothing after it
    np.testing.assert_allclose(np.delete(outputs[-1], 3), np.delete([load_hysteresis().series(pressures)][0][-1], 3))
    series = load_hysteresis().series(gap)
    np.testing.assert_allclose(series[-1], outputs[-1])


def test_a_configured_geometry_the_model_breaks_down_for_is_a_config_error_naming_the_unit(tmp_path):
    import shutil

    from osor_actuator import load_hand_model
    from osor_config import ConfigError

    from .processes import REPO

    shutil.copytree(REPO / "config", tmp_path / "config")
    actuators = tmp_path / "config" / "actuators.yaml"
    flat = actuators.read_text().replace("finger: {a1: 7.0, a2: 12.3,", "finger: {a1: 7.0, a2: 19.996,")
    actuators.write_text(flat)
    with np.errstate(all="ignore"), pytest.raises(ConfigError, match=r"units\.finger: chamber 0: the model is not"):
        load_hand_model(tmp_path / "config")
