"""The gesture library and planner."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from osor_config import ConfigError, config_dir
from osor_gestures.library import load_gesture_library
from osor_gestures.planner import PressureRamp, plan_gesture
from osor_msgs_py.layout import joint_index


@pytest.fixture(scope="module")
def library():
    return load_gesture_library()


def test_library_has_open_relax_fist_and_the_ten_numbers(library):
    for name in ["open", "relax", "fist", *(f"number_{d}" for d in range(10))]:
        assert name in library.names


def test_every_configured_gesture_is_within_reach_and_the_limits(library, hand_model):
    for gesture in library.gestures.values():
        plan = plan_gesture(gesture, hand_model)
        assert plan.unreachable == (), gesture.name
        assert np.all(plan.pressure_pa >= -50e3) and np.all(plan.pressure_pa <= 140e3)
        np.testing.assert_allclose(
            hand_model.equilibrium(plan.pressure_pa).angle_rad,
            gesture.resolved_targets(hand_model.rest_angle_rad),
            atol=1e-9,
        )


def test_relax_vents_everything_and_number_one_straightens_only_the_index(library, hand_model):
    assert np.abs(plan_gesture(library["relax"], hand_model).pressure_pa).max() < 1e-6
    pressures = plan_gesture(library["number_1"], hand_model).pressure_pa
    assert pressures[joint_index("index_proximal")] < 0 < pressures[joint_index("middle_proximal")]


def test_targets_beyond_reach_are_reported(library, hand_model):
    from osor_gestures.library import Gesture

    target = np.full(12, np.nan)
    target[joint_index("thumb_distal")] = np.deg2rad(170.0)  # past the flat-wall limit of the model
    plan = plan_gesture(Gesture("too_far", "", target), hand_model)
    # The thumb's two chambers are coupled, so both are named; no other chamber is touched.
    assert set(plan.unreachable) == {"thumb_proximal", "thumb_distal"}
    assert plan.pressure_pa[joint_index("thumb_distal")] == pytest.approx(140e3)
    others = [i for i in range(12) if i not in (joint_index("thumb_proximal"), joint_index("thumb_distal"))]
    np.testing.assert_allclose(plan.pressure_pa[others], 0.0, atol=1e-6)
    assert "beyond reach" in plan.summary()


def test_ramp_is_smooth_and_ends_on_target():
    ramp = PressureRamp(np.zeros(12), np.full(12, 100e3), start_time_s=10.0, duration_s=0.5)
    samples = np.array([ramp.at(10.0 + t) for t in np.linspace(0, 0.5, 51)])
    assert np.all(np.diff(samples[:, 0]) >= 0)
    np.testing.assert_array_equal(ramp.at(9.0), np.zeros(12))
    np.testing.assert_array_equal(ramp.at(11.0), np.full(12, 100e3))
    assert ramp.finished(10.5) and not ramp.finished(10.49)
    # Minimum jerk: halfway at the middle, and the rate (and acceleration) vanish at both ends.
    np.testing.assert_allclose(ramp.at(10.25), np.full(12, 50e3))
    rate = np.gradient(samples[:, 0], 0.01)
    assert abs(rate[0]) < 0.01 * rate.max() and abs(rate[-1]) < 0.01 * rate.max()
    np.testing.assert_allclose(rate.max(), 1.875 * 100e3 / 0.5, rtol=0.01)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "fingers: {pinky: curled, ring: curled, middle: curled, index: extended, thumb: thumb_across}",
            "fingers: {pinky: curled, toe: curled}",
            r"gestures\.number_1\.fingers\.toe: unknown finger",
        ),
        (
            "joints: {left_palm: 40.0, right_palm: -14.0}\n  fist:",
            "joints: {left_palm: 40.0, wrist: -14.0}\n  fist:",
            r"gestures\.open\.joints\.wrist: unknown joint",
        ),
        (
            "thumb: thumb_across}\n    joints: {left_palm: 60.0, right_palm: 15.0}\n\n",
            "thumb: clenched}\n    joints: {left_palm: 60.0, right_palm: 15.0}\n\n",
            "unknown posture 'clenched'",
        ),
        ("  relax:\n", "  Relax-Now:\n", "gesture name 'Relax-Now' must match"),
        (
            "extended: {proximal: 32.0, distal: 25.0}",
            "extended: {proximal: fast, distal: 25.0}",
            r"postures\.extended\.proximal: expected a finite number, got 'fast'",
        ),
    ],
)
def test_bad_gesture_files_are_rejected_naming_the_key(tmp_path: Path, old, new, message):
    path = tmp_path / "gestures.yaml"
    shutil.copy(config_dir() / "gestures.yaml", path)
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(ConfigError, match=message):
        load_gesture_library(path)


def test_unreadable_yaml_is_a_config_error(tmp_path: Path):
    path = tmp_path / "gestures.yaml"
    path.write_text("postures: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_gesture_library(path)
