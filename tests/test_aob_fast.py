"""The fast path, the pneumatics and the hysteresis operator of the simulated hand."""

import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from osor_actuator import FastHand
from osor_actuator.hysteresis import HysteresisError, PlayHysteresis
from osor_actuator.model_config import load_hand_model, load_hysteresis
from osor_actuator.slopes import TabulatedInverse
from osor_config import ConfigError, config_dir
from osor_msgs_py.layout import FINGERS, joint_index
from osor_sim.plant import valve_flow

DEG = np.pi / 180
DISTAL = [joint_index(f"{f}_distal") for f in FINGERS]


@pytest.fixture(scope="module")
def fast(hand_model):
    return FastHand(hand_model, -80e3, 200e3, 1001, "hermite")


def test_fast_path_matches_the_exact_model_within_a_millidegree(fast, hand_model, rng):
    pressure = rng.uniform(-50e3, 140e3, (200, 12))
    pressure[:60, DISTAL] = rng.uniform(-3e3, 3e3, (60, 5))  # around the closing kink at 0 Pa
    exact = hand_model.equilibrium(pressure).angle_rad
    approx = np.array([fast.angles(p)[0] for p in pressure])
    assert np.abs(approx - exact).max() < 1e-3 * DEG


def test_the_tabulated_inverse_gives_the_exact_inverse_s_pressures(hand_model, rng):
    """Within the operating range (the angles that -50..140 kPa reach, and beyond them to the
    brackets, where only +-inf is expected) to 1 Pa, the sensors' resolution being 50 Pa."""
    tabulated = TabulatedInverse(hand_model)
    reach = hand_model.equilibrium(np.array([np.full(12, -60e3), np.full(12, 150e3)])).angle_rad
    angles = rng.uniform(reach[0], reach[1], (2000, 12))
    angles[:100] = hand_model.rest_angle_rad + rng.uniform(-0.002, 0.002, (100, 12))  # across the kinks at rest
    for limits in ((-np.inf, np.inf), (-50e3, 140e3)):
        exact, approx = hand_model.pressures_for(angles, limits), tabulated.pressures_for(angles, limits)
        assert np.abs(approx - exact).max() < 1.0
    far = hand_model.rest_angle_rad + np.deg2rad([[200.0] * 12, [-200.0] * 12])
    np.testing.assert_array_equal(tabulated.pressures_for(far), hand_model.pressures_for(far))


def test_fast_path_is_as_accurate_across_a_palms_travel_stops(fast, hand_model, rng):
    """A stop kinks beta(p); each palm's grid puts its stops' pressures on nodes."""
    palm = hand_model.palm
    for stop in (palm.stop_low[0], palm.stop_high[0]):  # the left palm has both
        kink_pa = float(palm.pressure(np.full(2, stop))[0])
        pressure = np.full((200, 12), 20e3)
        pressure[:, [joint_index("left_palm"), joint_index("right_palm")]] = kink_pa + rng.uniform(-2e3, 2e3, (200, 2))
        exact = hand_model.equilibrium(pressure).angle_rad
        approx = np.array([fast.angles(p)[0] for p in pressure])
        assert np.abs(approx - exact).max() < 1e-4 * DEG, kink_pa


def test_fast_path_flags_pressures_beyond_its_table(fast):
    angles, outside = fast.angles(np.full(12, 250e3))
    assert outside.all() and np.all(np.isfinite(angles))
    assert not fast.angles(np.full(12, 100e3))[1].any()


def test_line_volumes_match_the_exact_model(fast, hand_model):
    angles = hand_model.equilibrium(np.linspace(-50e3, 140e3, 12)).angle_rad
    np.testing.assert_allclose(fast.line_volumes(angles), hand_model.line_volumes(angles), rtol=1e-6)


def test_valve_flow_is_choked_then_subsonic_and_never_reversed():
    upstream = np.full(5, 300e3)
    downstream = np.array([0.0, 0.3, 0.6, 0.99999, 1.0]) * 300e3
    flow = valve_flow(1e-10, upstream, downstream, critical=0.3)
    assert flow[0] == flow[1] == pytest.approx(1e-10 * 300e3)  # choked below the critical ratio
    assert flow[1] > flow[2] > flow[3] > flow[4] == 0.0
    assert valve_flow(1e-10, np.array([1e5]), np.array([2e5]), 0.3)[0] == 0.0


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-60e3, 160e3), min_size=2, max_size=300))
def test_hysteresis_never_moves_against_the_input(path):
    operator = PlayHysteresis(np.array([3e3, 8e3, 15e3]), np.full(3, 0.2), 15e3, 1)
    operator.reset(np.array([path[0]]))
    previous_input, previous_output = path[0], operator.update(np.array([path[0]]))[0]
    for value in path[1:]:
        output = operator.update(np.array([value]))[0]
        assert np.sign(output - previous_output) * np.sign(value - previous_input) >= 0
        previous_input, previous_output = value, output


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-50e3, 140e3), min_size=1, max_size=40),
    st.lists(st.floats(-50e3, 140e3), min_size=12, max_size=12),
)
def test_the_operator_s_inverse_gives_the_effective_pressures_asked_for(history, targets):
    """From any memory, a monotone ramp to ``input_for(target)`` ends at the target's effective
    pressure, or at the limit nearest to it where the limits cannot reach it."""
    operator = load_hysteresis()
    operator.reset(np.zeros(12))
    operator.series(np.repeat(np.array(history)[:, None], 12, axis=1))
    target = np.array(targets)
    command = operator.input_for(target, -50e3, 140e3)
    assert np.all((command >= -50e3) & (command <= 140e3))
    ramp = np.linspace(np.full(12, history[-1]), command, 50)  # from the present pressure
    reached = operator.series(ramp)[-1]
    at_limit = np.isclose(command, -50e3) | np.isclose(command, 140e3)
    np.testing.assert_allclose(reached[~at_limit], target[~at_limit], atol=1e-3)
    assert operator.input_for(np.zeros(12), -50e3, 140e3).tolist() == [0.0] * 12


def test_hysteresis_that_could_reverse_is_rejected():
    with pytest.raises(HysteresisError, match="must be > 0"):
        PlayHysteresis(np.array([10e3]), np.array([0.9]), 15e3, 1)


def test_out_of_domain_geometry_is_rejected_with_key_value_and_reason(tmp_path: Path):
    config = tmp_path / "config"
    shutil.copytree(config_dir(), config)
    path = config / "actuators.yaml"
    path.write_text(
        path.read_text().replace("finger: {a1: 7.0, a2: 12.3, b1: 25.0", "finger: {a1: 7.0, a2: 12.3, b1: 5.0")
    )
    with pytest.raises(
        ConfigError, match=r"units\.finger\.b1: 5 is outside the model's validity domain: must exceed a1"
    ):
        load_hand_model(config)
    path.write_text(path.read_text().replace("b1: 5.0", "b1: 25.0").replace("R: 0.32, m: 3}   #", "R: 0.7, m: 3}   #"))
    with pytest.raises(ConfigError, match=r"units\.finger\.R: 0.7 .*asymmetric ratio lies in \[0, 0.5\]"):
        load_hand_model(config)


def test_a_print_with_spread_differs_reproducibly_from_the_nominal_hand(hand_model):
    from osor_actuator.model_config import ManufacturingSpread

    spread = ManufacturingSpread(modulus_relative_std=0.03, rest_angle_std_rad=1.0 * DEG)
    prints = [load_hand_model(spread=spread, rng=np.random.default_rng(seed)) for seed in (4, 4, 5)]
    p = np.full(12, 100e3)
    angles = [m.equilibrium(p).angle_rad for m in prints]
    np.testing.assert_array_equal(angles[0], angles[1])
    assert np.abs(angles[0] - angles[2]).max() > 0.1 * DEG
    assert np.abs(angles[0] - hand_model.equilibrium(p).angle_rad).max() < 5 * DEG


def test_held_moments_match_the_exact_model(fast, hand_model, rng):
    """Joints held between their rest and their free equilibrium (where contact holds them), at
    random pressures: the tables give the exact model's moments to a few millionths of a newton
    metre (a finger presses with 0.1 N m and more at full pressure), the palms' travel stops
    included."""
    pressure = rng.uniform(-50e3, 140e3, 12)
    free = hand_model.equilibrium(pressure).angle_rad
    held = hand_model.rest_angle_rad + rng.uniform(0.0, 1.0, (50, 12)) * (free - hand_model.rest_angle_rad)
    np.testing.assert_allclose(
        fast.held_moments_nm(pressure, held), hand_model.held_moments_nm(pressure, held), rtol=0.0, atol=5e-6
    )
