"""Configuration mistakes found when loading, naming the file, the key and the closest valid one;
the packaged defaults; exporting them."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from osor_actuator import load_hand_model
from osor_cli.configuration import NODE_PARAMETERS, check_configuration, export_configuration
from osor_config import CONFIG_DIR_ENV, ConfigError
from osor_config.loader import default_config_dir
from osor_config.parameters import read_node_parameters
from osor_gestures.library import load_gesture_library
from osor_kinematics import load_hand_kinematics
from osor_sim.settings import load_sim_settings

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def config(tmp_path, monkeypatch) -> Path:
    """A copy of the default configuration, in use."""
    folder = tmp_path / "config"
    export_configuration(folder, overwrite=False)
    monkeypatch.setenv(CONFIG_DIR_ENV, str(folder))
    return folder


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


def test_the_default_configuration_is_the_repositorys_config_folder():
    assert default_config_dir().samefile(REPO / "config")
    check_configuration(None, ["driver", "gestures", "recorder", "demo"], simulated=True)


def test_a_misspelled_parameter_names_the_closest_valid_one(config):
    _edit(config / "nodes.yaml", "max_pressure_kpa:", "max_presure_kpa:")
    with pytest.raises(
        ConfigError, match=r"nodes.yaml: driver: unknown parameter 'max_presure_kpa'; did you mean 'max_pressure_kpa'\?"
    ):
        read_node_parameters(config / "nodes.yaml", NODE_PARAMETERS)


def test_a_misspelled_node_section_names_the_closest_node(config):
    _edit(config / "nodes.yaml", "driver:\n", "drivr:\n")
    with pytest.raises(ConfigError, match=r"drivr: unknown node; did you mean 'driver'\?"):
        check_configuration(None, ["driver"], simulated=True)


def test_integers_are_accepted_where_floats_are_expected(config):
    _edit(config / "nodes.yaml", "slew_kpa_per_s: 1000.0", "slew_kpa_per_s: 1000")
    values = read_node_parameters(config / "nodes.yaml", NODE_PARAMETERS)["driver"]
    assert values["slew_kpa_per_s"] == 1000.0 and isinstance(values["slew_kpa_per_s"], float)


def test_a_value_of_the_wrong_type_or_out_of_range_is_refused(config):
    _edit(config / "nodes.yaml", "slew_kpa_per_s: 1000.0", "slew_kpa_per_s: fast")
    with pytest.raises(ConfigError, match="slew_kpa_per_s: expected a finite number, got 'fast'"):
        check_configuration(None, ["driver"], simulated=True)


def test_inverted_limits_are_found_before_anything_starts(config):
    _edit(config / "nodes.yaml", "min_pressure_kpa: [-50.0,", "min_pressure_kpa: [150.0,")
    with pytest.raises(ConfigError, match="pinky_proximal: minimum 150000 Pa is above maximum 140000 Pa"):
        check_configuration(None, ["driver"], simulated=True)


@pytest.mark.parametrize(
    ("file", "old", "new", "message"),
    [
        # A required key misspelled is missing, and the misspelling named; an optional one is unknown.
        (
            "sim.yaml",
            "telemetry_rate_hz:",
            "telemetry_rte_hz:",
            "telemetry_rate_hz: missing (the file has 'telemetry_rte_hz': a misspelling?)",
        ),
        ("sim.yaml", "  noise_kpa:", "  nois_kpa:", "pressure_sensor.noise_kpa: missing (the file has 'nois_kpa'"),
        ("sim.yaml", "  imu_stop: null", "  imu_stp: null", "faults.imu_stp: unknown key; did you mean 'imu_stop'?"),
        ("sim.yaml", "seed: 1 ", "seed: 1\nsede: 2 ", "sede: unknown key; did you mean 'seed'?"),
        ("actuators.yaml", "material:", "materail:", "material: missing (the file has 'materail'"),
        (
            "actuators.yaml",
            "  effective_modulus_mpa:",
            "  extra_key: 1\n  effective_modulus_mpa:",
            "material.extra_key: unknown key",
        ),
        ("actuators.yaml", "hysteresis:", "hysteresys:", "hysteresys: unknown key"),
        (
            "kinematics.yaml",
            "imu_position_mm:",
            "imu_positions_mm:",
            "imu_position_mm: missing (the file has 'imu_positions_mm'",
        ),
        # A key from a folder exported when the mounting was geometry: where it belongs now.
        (
            "kinematics.yaml",
            "segment_radius_mm:",
            "palm_base_yaw_pitch_roll_deg: [0.0, 0.0, 0.0]\nsegment_radius_mm:",
            "palm_base_yaw_pitch_roll_deg: does not belong in this file; it is sim.yaml's mounting_yaw_pitch_roll_deg",
        ),
    ],
)
def test_an_unknown_key_in_a_configuration_file_is_an_error(config, file, old, new, message):
    _edit(config / file, old, new)
    with pytest.raises(ConfigError, match=rf"{re.escape(file)}: .*{re.escape(message)}"):
        load_sim_settings()
        load_hand_model()
        load_hand_kinematics()


def test_a_gesture_given_twice_is_an_error_not_a_replacement(config):
    text = (config / "gestures.yaml").read_text()
    assert "\ngestures:\n" in text
    (config / "gestures.yaml").write_text(
        text.replace("\ngestures:\n", "\ngestures:\n  fist:\n    description: another fist\n", 1)
    )
    with pytest.raises(ConfigError, match="duplicate key 'fist'"):
        load_gesture_library()


def test_a_misspelled_gesture_key_is_an_error(config):
    _edit(
        config / "gestures.yaml",
        "    joints: {left_palm: 60.0, right_palm: 15.0}",
        "    joint: {left_palm: 60.0, right_palm: 15.0}",
    )
    with pytest.raises(ConfigError, match=r"gestures\.fist\.joint: unknown key; did you mean 'joints'\?"):
        load_gesture_library()


def test_export_refuses_to_overwrite_unless_asked_and_reports_an_unusable_folder(tmp_path):
    written = export_configuration(tmp_path / "mine", overwrite=False)
    assert {p.name for p in written} >= {"nodes.yaml", "sim.yaml", "actuators.yaml", "kinematics.yaml", "gestures.yaml"}
    with pytest.raises(ConfigError, match="exists; pass --force"):
        export_configuration(tmp_path / "mine", overwrite=False)
    export_configuration(tmp_path / "mine", overwrite=True)
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(ConfigError, match="cannot write the configuration to"):
        export_configuration(blocker / "config", overwrite=False)
    shutil.rmtree(tmp_path / "mine")


def test_a_value_given_by_the_caller_still_leaves_the_files_key_known(config):
    """An override (the benchmark's quadrature order) is not a reason to call the file's key unknown."""
    assert load_hand_model(quadrature_order=8) is not None
