"""The tabulated pressure <-> angle response: monotone, invertible, and strict about its config."""

import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from osor_actuator import load_actuator_response
from osor_config import ConfigError, config_dir
from osor_msgs_py.layout import joint_index


def test_vented_hand_rests_at_its_pre_bend(response):
    np.testing.assert_allclose(response.angle_rad(np.zeros(12)), response.rest_angle_rad, atol=1e-12)
    assert np.rad2deg(response.rest_angle_rad[joint_index("index_proximal")]) == pytest.approx(45.0)


def test_response_reproduces_the_papers_ranges(response):
    low = np.rad2deg(response.angle_rad(np.full(12, -50e3)))
    high = np.rad2deg(response.angle_rad(np.full(12, 140e3)))
    whole_finger = (high[joint_index("middle_proximal")] + high[joint_index("middle_distal")]) - (
        low[joint_index("middle_proximal")] + low[joint_index("middle_distal")]
    )
    assert whole_finger == pytest.approx(167.0, rel=0.10)  # paper Sec. V-B: MF/IF range 167 deg
    assert high[joint_index("right_palm")] - low[joint_index("right_palm")] == pytest.approx(40.0, rel=0.15)
    assert high[joint_index("left_palm")] - low[joint_index("left_palm")] == pytest.approx(28.0, rel=0.15)


@given(st.lists(st.floats(-50e3, 140e3), min_size=12, max_size=12))
def test_inverse_undoes_forward(pressures):
    response = load_actuator_response()
    pressure = np.array(pressures)
    recovered = response.pressure_pa(response.angle_rad(pressure))
    np.testing.assert_allclose(recovered, pressure, atol=1e-3)


def test_forward_is_monotone_and_saturates(response):
    grid = np.linspace(-80e3, 200e3, 561)
    angles = np.array([response.angle_rad(np.full(12, p)) for p in grid])
    assert np.all(np.diff(angles, axis=0) >= 0)
    inside = (grid > -50e3) & (grid < 140e3)
    assert np.all(np.diff(angles[inside], axis=0) > 0)
    np.testing.assert_array_equal(angles[0], response.min_angle_rad)
    np.testing.assert_array_equal(angles[-1], response.max_angle_rad)


@pytest.fixture
def config_copy(tmp_path: Path) -> Path:
    shutil.copytree(config_dir(), tmp_path / "config")
    return tmp_path / "config"


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


def test_non_monotone_knots_are_rejected_naming_the_key(config_copy):
    _edit(config_copy / "actuators.yaml", "[-24.610, 0.0, 10.734", "[-24.610, 0.0, -10.734")
    with pytest.raises(ConfigError, match=r"responses\.finger_proximal\.angle_deg: must increase strictly"):
        load_actuator_response(config_copy)


def test_a_missing_response_is_rejected(config_copy):
    _edit(config_copy / "actuators.yaml", "  left_palm:             #", "  left_palm_typo:        #")
    with pytest.raises(ConfigError, match="no response for joint left_palm"):
        load_actuator_response(config_copy)
