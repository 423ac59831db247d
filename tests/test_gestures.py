"""The gesture library and planner."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from osor_config import ConfigError, config_dir
from osor_gestures.library import KINDS, GestureLibrary, load_gesture_library
from osor_gestures.planner import PressureRamp, plan_gesture
from osor_msgs_py.layout import FINGERS, JOINT_NAMES, joint_index


@pytest.fixture(scope="module")
def library():
    return load_gesture_library()


def test_library_has_what_the_paper_shows(library):
    for name in ["open", "relax", "fist", *(f"number_{d}" for d in range(10))]:
        assert name in library.names
    kinds = {g.kind for g in library.gestures.values()}
    assert kinds == set(KINDS)
    oppositions = [g for g in library.gestures.values() if g.kind == "opposition"]
    assert len(oppositions) == 4
    grasps = [g for g in library.gestures.values() if g.kind == "grasp" and g.description.split(",")[0].isdigit()]
    assert sorted(int(g.description.split(",")[0]) for g in grasps) == list(range(1, 17))  # Cutkosky's 16
    for name in ["pinch_tissue", "pinch_stick", "ball_thumb_index", "ball_thumb_middle", "ball_thumb_pinky"]:
        assert library[name].kind == "pinch"
    assert library["palm_grasp"].kind == "palm"
    assert {"hook_index", "large_wrap_two_finger"} <= set(library.names)


def test_oppositions_bring_the_thumb_pad_to_each_fingertip_pad_skin_to_skin(library, hand_model, kinematics):
    thumb = FINGERS.index("thumb")
    for finger in ["index", "middle", "ring", "pinky"]:
        angles = library[f"thumb_to_{finger}"].resolved_targets(hand_model.rest_angle_rad)
        pads, normals = kinematics.fingertip_pads(angles)
        other = FINGERS.index(finger)
        assert np.linalg.norm(pads[thumb] - pads[other]) < 3e-3, finger
        # The tips' lines stay a finger's thickness apart: the pads meet, the fingers do not overlap.
        tips = kinematics.fingertip_positions(angles)
        assert np.linalg.norm(tips[thumb] - tips[other]) > kinematics.segment_radius_m, finger
    ball = library["ball_thumb_middle"].resolved_targets(hand_model.rest_angle_rad)
    pads, normals = kinematics.fingertip_pads(ball)
    middle = FINGERS.index("middle")
    assert np.linalg.norm(pads[thumb] - pads[middle]) == pytest.approx(0.06, abs=3e-3)  # the ball's diameter
    assert normals[thumb] @ normals[middle] < -0.5  # the pads face each other across the ball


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
        ("  relax:\n    kind: basic", "  relax:\n    kind: dance", "gestures.relax.kind: unknown kind 'dance'"),
        (
            "joints: {left_palm: 66.0, right_palm: 18.0}",
            "joints: {left_palm: 66.0, right_palm: 35.0}",
            r"palm_grasp\.joints\.right_palm: right_palm at 35\.0 deg is beyond the joint's reach -20\.\d\.\.20",
        ),
        (
            "opposition: {finger: index}",
            "opposition: {finger: thumb}",
            r"gestures\.thumb_to_index\.opposition\.finger: 'thumb': the thumb opposes one of",
        ),
        (
            "opposition: {finger: index, gap_mm: 8.0}",
            "opposition: {finger: index, gap_mm: 8.0, speed: 2}",
            r"gestures\.pinch_stick\.opposition\.speed: unknown key; valid: finger, gap_mm",
        ),
        (
            "    opposition: {finger: index, gap_mm: 8.0}\n    fingers: {middle: pinch}",
            "    opposition: {finger: index, gap_mm: 8.0}\n    fingers: {index: pinch}",
            r"gestures\.pinch_stick\.fingers\.index: the opposition already sets index_proximal",
        ),
        (
            "opposition: {finger: pinky, gap_mm: 60.0}",
            "opposition: {finger: pinky, gap_mm: 140.0}",
            r"gestures\.ball_thumb_pinky\.opposition\.finger: the thumb.s pad comes no closer than",
        ),
        (
            "steps: [number_0, number_1,",
            "steps: [number_0, number_11,",
            r"sequences\.counting\.steps\[1\]: unknown gesture",
        ),
        (
            "      - {gesture: open, hold_s: 0.5}",
            "      - {gesture: open, hold: 0.5}",
            r"steps\[0\]\.hold: unknown key",
        ),
        (
            "  counting:\n    description",
            "  fist:\n    description",
            r"sequences\.fist: 'fist' is a gesture's name too",
        ),
        (
            "extended: {proximal: 32.0, distal: 25.0}",
            "extended: {proximal: fast, distal: 25.0}",
            r"postures\.extended\.proximal: expected a finite number, got 'fast'",
        ),
    ],
)
def test_bad_gesture_files_are_rejected_naming_the_key_or_step(tmp_path: Path, old, new, message):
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


def test_osor_gestures_json_lists_every_gesture_with_its_targets(capsys, library):
    import json

    from osor_cli.main import main

    assert main(["gestures", "--json"]) == 0
    document = json.loads(capsys.readouterr().out)
    listed = {entry["name"]: entry for entry in document["gestures"]}
    assert list(listed) == list(library.names)
    fist = listed["fist"]
    assert fist["kind"] == "basic" and fist["description"]
    assert fist["targets_deg"]["index_proximal"] == pytest.approx(80.0)
    assert listed["relax"]["targets_deg"]["index_proximal"] is None
    assert set(fist["targets_deg"]) == set(JOINT_NAMES)
    sequences = {entry["name"]: entry for entry in document["sequences"]}
    assert list(sequences) == list(library.sequences)
    assert sequences["pick_tissue"]["steps"] == [
        {"gesture": "open", "hold_s": 0.5, "transition_s": None},
        {"gesture": "pinch_tissue", "hold_s": 0.5, "transition_s": None},
    ]


def test_osor_gestures_lists_sequences_and_describes_a_gesture_or_a_sequence(capsys, library, hand_model):
    from osor_cli.main import main

    assert main(["gestures"]) == 0
    rows = [line.split()[:2] for line in capsys.readouterr().out.splitlines()]
    assert [name for name, _ in rows] == [*library.names, *library.sequences]
    assert dict(rows)["pick_tissue"] == "sequence"

    assert main(["gestures", "fist"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"fist (basic): {library['fist'].description}"
    planned = plan_gesture(library["fist"], hand_model).pressure_pa / 1e3
    table = {line.split()[0]: line.split()[1:] for line in lines[2 : 2 + len(JOINT_NAMES)]}
    assert list(table) == list(JOINT_NAMES)
    assert table["index_proximal"] == ["80.0", f"{planned[joint_index('index_proximal')]:.1f}"]

    assert main(["gestures", "relax"]) == 0
    resting = capsys.readouterr().out.splitlines()[2 : 2 + len(JOINT_NAMES)]
    assert all(line.split()[1:] == ["rests", "0.0"] for line in resting), resting
    assert main(["gestures", "pick_and_place"]) == 0
    steps = capsys.readouterr().out.splitlines()[1:]
    assert len(steps) == len(library.sequences["pick_and_place"].steps)
    assert steps[1].startswith("2. ") and "moved in 1 s, held 3 s once settled" in " ".join(steps)

    assert main(["gestures", "pinch_tisue"]) == 1
    assert "unknown gesture or sequence 'pinch_tisue'; did you mean 'pinch_tissue'?" in capsys.readouterr().err


def test_osor_gestures_names_a_bad_file(tmp_path: Path, capsys, monkeypatch):
    from osor_cli.main import main
    from osor_config import CONFIG_DIR_ENV

    for name in ("actuators.yaml", "kinematics.yaml", "gestures.yaml"):
        shutil.copy(config_dir() / name, tmp_path / name)
    path = tmp_path / "gestures.yaml"
    path.write_text(path.read_text().replace("opposition: {finger: ring}", "opposition: {finger: toe}"))
    monkeypatch.setenv(CONFIG_DIR_ENV, str(tmp_path))  # as --config-dir sets it, undone after the test
    assert main(["gestures"]) == 2
    assert "gestures.thumb_to_ring.opposition.finger: 'toe'" in capsys.readouterr().err


def test_sequences_name_known_gestures_and_run_step_by_step(library):
    from osor_gestures.motion import MoveOutcome
    from osor_gestures.sequence import SequenceRun

    assert {"counting", "fingertip_rolling", "pick_and_place"} <= set(library.sequences)
    counting = library.sequences["counting"]
    assert [step.gesture for step in counting.steps] == [f"number_{d}" for d in range(10)]
    place = library.sequences["pick_and_place"].steps
    assert place[1].gesture == "medium_wrap" and place[1].hold_s == 3.0 and place[1].transition_s == 1.0

    run = SequenceRun(library.sequences["pick_and_place"])
    time_s, seen = 0.0, [run.step.gesture]
    for reached in (True, False, True, True):
        assert run.next_due(time_s) is None  # nothing is due while a step moves
        run.settled(MoveOutcome(run.step.gesture, reached, 1.0, "index_distal", 0.05, 0.02, (), ()), time_s)
        assert run.next_due(time_s + run.step.hold_s - 0.01) is None
        step = run.next_due(time_s + run.step.hold_s)
        time_s += 5.0
        if step is not None:
            seen.append(step.gesture)
    assert seen == ["open", "medium_wrap", "open", "relax"] and run.finished
    success, summary = run.summary()
    assert not success and summary.startswith("pick_and_place: 4 steps, 3 reached; medium_wrap: not reached")

    carry = SequenceRun(library.sequences["carry_ball_middle"])
    for held in ((), ("middle_proximal", "middle_distal")):  # open, then the hook grasps the ball
        carry.settled(MoveOutcome(carry.step.gesture, True, 1.0, "middle_distal", 0.2, 0.1, (), held), time_s)
        carry.next_due(time_s + carry.step.hold_s)
    assert carry.finished
    assert carry.summary() == (
        True,
        "carry_ball_middle: 2 steps, 2 reached; "
        "hook_ball_middle: grasped, held by contact: middle_proximal, middle_distal",
    )


def test_the_gallery_draws_every_gesture(tmp_path: Path, library, hand_model, kinematics):
    from osor_cli.gallery import plot_gallery
    from osor_kinematics.skeleton import hand_strips

    strips = hand_strips(kinematics, library["thumb_to_index"].resolved_targets(hand_model.rest_angle_rad))
    assert len(strips) == 3 + len(FINGERS)
    # The thumb's line ends within two finger thicknesses of the index's: their pads touch.
    assert np.linalg.norm(strips[-1][-1] - strips[-2][-1]) < 2 * kinematics.segment_radius_m + 3e-3
    path = tmp_path / "gallery.png"
    few = GestureLibrary({name: library[name] for name in ("relax", "fist", "thumb_to_index")})
    plot_gallery(few, kinematics, hand_model.rest_angle_rad, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
