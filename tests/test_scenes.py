"""Scenes: validated like the rest of the configuration, and what a scene leaves out is never
computed, fused or published."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

from osor_cli.configuration import NODE_PARAMETERS, check_configuration, export_configuration
from osor_cli.scenes import run_scenes, scene_params_file
from osor_config import CONFIG_DIR_ENV, ConfigError
from osor_config.parameters import read_node_parameters, with_defaults
from osor_config.scenes import DEFAULT_SCENE, load_scene, scene_names
from osor_driver.core import DriverSettings
from osor_driver.parameters import DRIVER_PARAMETERS, settings_from_parameters
from osor_gestures.parameters import joint_indices
from osor_msgs_py.layout import IMU_NAMES, JOINT_NAMES, joint_index
from osor_sim.settings import load_sim_settings

from .simhand import SimulatedHand
from .tolerances import LIVE_ANGLE_TOLERANCE_RAD


@pytest.fixture
def config(tmp_path, monkeypatch):
    """A copy of the default configuration, in use."""
    folder = tmp_path / "config"
    export_configuration(folder, overwrite=False)
    monkeypatch.setenv(CONFIG_DIR_ENV, str(folder))
    return folder


def test_the_shipped_scenes_load_and_the_default_changes_nothing():
    assert {"full", "idle", "pinch"} <= set(scene_names())
    for name in scene_names():
        assert load_scene(name).description
    full = load_scene(DEFAULT_SCENE)
    assert not full.changes_parameters and not full.absent_imus and len(full.active_joints) == 12
    assert load_sim_settings(scene=full) == load_sim_settings()


def test_a_scene_needs_the_imus_of_its_joints_and_nothing_else():
    pinch = load_scene("pinch")
    assert [JOINT_NAMES[j] for j in pinch.active_joints] == [
        "index_proximal",
        "index_distal",
        "thumb_proximal",
        "thumb_distal",
    ]
    assert set(pinch.absent_imus) == set(IMU_NAMES) - {
        "palm_base",
        "right_palm",
        "index_proximal",
        "index_distal",
        "thumb_proximal",
        "thumb_distal",
    }


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("description: x\njoints: [index_proximl]\n", "unknown joint 'index_proximl'; did you mean 'index_proximal'?"),
        ("description: x\njoints: [index_distal, index_distal]\n", "listed twice"),
        ("description: ''\n", "description: must not be empty"),
        ("description: x\nfingers: [index]\n", "fingers: unknown key"),
        ("description: x\ndriver: 3\n", "driver: expected a mapping"),
        ("joints: all\n", "description: missing"),
    ],
)
def test_a_bad_scene_file_is_an_error_naming_the_file_and_key(config, text, message):
    (config / "scenes" / "bad.yaml").write_text(text)
    with pytest.raises(ConfigError, match=message) as caught:
        load_scene("bad")
    assert "bad.yaml" in str(caught.value) or "unknown joint" in str(caught.value)


def test_an_unknown_scene_names_the_closest():
    with pytest.raises(ConfigError, match="unknown scene 'pnch'; did you mean 'pinch'"):
        load_scene("pnch")


def test_a_configuration_folder_without_scenes_runs_the_whole_hand(config):
    for path in (config / "scenes").iterdir():
        path.unlink()
    assert scene_names() == [DEFAULT_SCENE]
    assert not load_scene(DEFAULT_SCENE).changes_parameters


def test_a_scene_s_overrides_are_checked_as_the_files_they_override(config, tmp_path):
    (config / "scenes" / "noisy.yaml").write_text("description: x\nsim:\n  imu:\n    gyro_noise_rad_s: 5.0\n")
    with pytest.raises(ConfigError, match=r"with scene noisy: imu.gyro_noise_rad_s: 5.0 is outside"):
        load_sim_settings(scene=load_scene("noisy"))
    (config / "scenes" / "typo.yaml").write_text("description: x\ndriver:\n  imu_rate_hzz: 10\n")
    params = scene_params_file(load_scene("typo"), None, tmp_path)
    assert "scene_typo" in params.name
    with pytest.raises(ConfigError, match=r"imu_rate_hzz.*did you mean 'imu_rate_hz'"):
        check_configuration(params, ["driver"], simulated=True, scene=load_scene("typo"))
    (config / "scenes" / "gesture.yaml").write_text("description: x\ngesture: pinch_tisue\n")
    with pytest.raises(ConfigError, match=r"scene gesture: 'pinch_tisue' is no gesture or sequence of gestures\.yaml"):
        check_configuration(None, ["gestures"], simulated=False, scene=load_scene("gesture"))
    (config / "scenes" / "sequence.yaml").write_text("description: x\ngesture: counting\n")
    check_configuration(None, ["gestures"], simulated=False, scene=load_scene("sequence"))


def test_a_scene_records_what_it_asks_and_its_node_sections_are_checked(config, tmp_path):
    (config / "scenes" / "joints_only.yaml").write_text(
        "description: x\nrecorder:\n  topics: [/osor/joint_states]\n  exclude: []\n"
    )
    scene = load_scene("joints_only")
    params = scene_params_file(scene, None, tmp_path)
    recorder = read_node_parameters(params, NODE_PARAMETERS, only="recorder")["recorder"]
    assert recorder["topics"] == ("/osor/joint_states",) and recorder["exclude"] == ()
    check_configuration(params, ["driver", "recorder"], simulated=True, scene=scene)
    (config / "scenes" / "bad_node.yaml").write_text("description: x\nrecorder:\n  topiks: []\n")
    with pytest.raises(ConfigError, match="topiks"):
        check_configuration(scene_params_file(load_scene("bad_node"), None, tmp_path), ["recorder"], simulated=False)


def test_the_pinch_scene_holds_the_other_chambers_vented_and_leaves_out_their_imus(tmp_path):
    scene = load_scene("pinch")
    params = scene_params_file(scene, None, tmp_path)
    values = with_defaults(DRIVER_PARAMETERS, read_node_parameters(params, NODE_PARAMETERS, only="driver")["driver"])
    settings = settings_from_parameters(values)
    inactive = list(scene.inactive_joints)
    assert np.all(settings.limits.min_pa[inactive] == 0) and np.all(settings.limits.max_pa[inactive] == 0)
    assert settings.limits.max_pa[list(scene.active_joints)].min() == 140e3
    assert [IMU_NAMES[i] for i in settings.absent_imus] == list(scene.absent_imus)
    assert values["imu_rate_hz"] == 0  # the scene's own value, over nodes.yaml's
    gestures = yaml.safe_load(params.read_text())["gestures"]["ros__parameters"]
    assert joint_indices(gestures["inactive_joints"]) == scene.inactive_joints  # the gestures leave them vented
    assert len(gestures) > 1  # and keep nodes.yaml's own values


def test_the_ball_scene_puts_a_ball_before_the_middle_finger_and_refuses_one_inside_the_hand(config, tmp_path):
    scene = load_scene("ball")
    assert [o.name for o in load_sim_settings(scene=scene).objects] == ["ball"]
    assert scene.active_joints == (joint_index("middle_proximal"), joint_index("middle_distal"))
    check_configuration(scene_params_file(scene, None, tmp_path), ["driver", "gestures"], simulated=True, scene=scene)
    text = (config / "scenes" / "ball.yaml").read_text().replace("[40.0, -5.0, -50.0]", "[110.0, 0.0, -50.0]")
    (config / "scenes" / "ball_inside.yaml").write_text(text)
    inside = load_scene("ball_inside")
    with pytest.raises(ConfigError, match=r"object ball: overlaps the \w+ segment of the resting hand"):
        check_configuration(None, ["driver"], simulated=True, scene=inside)


def test_a_scene_without_an_imu_never_computes_fuses_or_reports_it(kinematics):
    scene = load_scene("pinch")
    sim_settings = dataclasses.replace(load_sim_settings(scene=scene), ticks_per_wake=4)
    absent = [IMU_NAMES.index(name) for name in scene.absent_imus]
    hand = SimulatedHand(
        sim_settings, kinematics, DriverSettings(absent_imus=tuple(absent)), output_every=5, connect=False
    )
    computed = []
    bank = hand.plant.imus
    sample = bank._sample
    bank._sample = lambda *args: computed.append(args[-1]) or sample(*args)
    hand.runner.connect()
    hand.command(np.where(np.isin(np.arange(12), scene.active_joints), 60e3, 0.0))
    hand.run(2.0)
    assert computed and all(np.array_equal(imus, bank._present_index) for imus in computed)
    last = hand.samples[-1]
    assert not last.imu_valid[absent].any() and last.imu_valid[bank._present_index].all()
    # Unknown: the joints an absent IMU would measure. Measured: the others, the vented right palm too.
    frames = hand.core.frames
    unmeasured = np.isin(frames.parent_imu, absent) | np.isin(frames.child_imu, absent)
    assert unmeasured.sum() == 7 and not last.joint_valid[unmeasured].any()
    assert np.isnan(last.angle_rad[unmeasured]).all()
    assert last.joint_valid[~unmeasured].all()
    error_rad = np.abs(last.angle_rad[~unmeasured] - hand.plant.angle_rad[~unmeasured])
    assert error_rad.max() < LIVE_ANGLE_TOLERANCE_RAD
    assert not hand.log.messages("warning") and not hand.log.messages("error")
    assert not hand.core.imu_health.faulty.any()


def test_osor_scenes_lists_and_describes(capsys):
    assert run_scenes(None) == 0
    listing = capsys.readouterr().out
    assert all(name in listing for name in ("full", "idle", "pinch"))
    assert run_scenes("pinch") == 0
    description = capsys.readouterr().out
    assert "vented (0 kPa): pinky_proximal" in description and "absent IMUs: left_palm" in description
    assert "gesture: pinch_tissue" in description
