"""The interface contract is self-consistent and matches the paper's hand."""

from collections import Counter

import numpy as np
import pytest

from osor_msgs_py import layout, names
from osor_msgs_py.layout import NUM_CHAMBERS, NUM_JOINTS, coupled_chambers, joint_index


def test_twelve_joints_each_driven_by_its_own_chamber():
    assert layout.NUM_JOINTS == 12
    assert len(set(layout.CHAMBER_NAMES)) == 12
    assert [j.channel for j in layout.JOINTS] == list(range(12))
    assert Counter(j.kind for j in layout.JOINTS) == {
        layout.ChamberKind.FINGER_PROXIMAL: 5,
        layout.ChamberKind.FINGER_DISTAL: 5,
        layout.ChamberKind.PALM: 2,
    }


def test_palm_regions_hold_the_channels_of_fig6():
    # Paper Sec. IV: 5 channels in the left palm, 4 in the middle palm, 3 in the right palm.
    sizes = {region: len(channels) for region, channels in layout.REGION_CHANNELS.items()}
    assert sizes == {layout.PalmRegion.LEFT: 5, layout.PalmRegion.MIDDLE: 4, layout.PalmRegion.RIGHT: 3}
    every_channel = sorted(c for channels in layout.REGION_CHANNELS.values() for c in channels)
    assert every_channel == list(range(12))
    left = {layout.JOINT_NAMES[c] for c in layout.REGION_CHANNELS[layout.PalmRegion.LEFT]}
    assert left == {"pinky_proximal", "pinky_distal", "ring_proximal", "ring_distal", "left_palm"}
    right = {layout.JOINT_NAMES[c] for c in layout.REGION_CHANNELS[layout.PalmRegion.RIGHT]}
    assert right == {"thumb_proximal", "thumb_distal", "right_palm"}


def test_thirteen_imus_and_each_joint_measured_by_a_parent_child_pair():
    assert layout.NUM_IMUS == 13
    assert len(set(layout.IMU_NAMES)) == 13
    # Every segment but the palm base is the child of exactly one joint.
    assert sorted(layout.JOINT_CHILD_IMU.tolist()) == list(range(1, 13))
    assert np.all(layout.JOINT_PARENT_IMU != layout.JOINT_CHILD_IMU)
    for joint in layout.JOINTS:
        assert layout.IMU_NAMES[layout.JOINT_CHILD_IMU[joint.index]] == joint.child_segment
        assert layout.IMU_NAMES[layout.JOINT_PARENT_IMU[joint.index]] == joint.parent_segment


def test_fingers_sit_on_their_palm_regions():
    assert layout.JOINTS[layout.joint_index("thumb_proximal")].parent_segment == "right_palm"
    assert layout.JOINTS[layout.joint_index("pinky_proximal")].parent_segment == "left_palm"
    assert layout.JOINTS[layout.joint_index("index_proximal")].parent_segment == "palm_base"
    assert layout.JOINTS[layout.joint_index("index_distal")].parent_segment == "index_proximal"


def test_default_limits_are_the_papers_range():
    assert layout.DEFAULT_MIN_PRESSURE_PA == -50e3
    assert layout.DEFAULT_MAX_PRESSURE_PA == 140e3


def test_names_live_under_the_graphs_namespace():
    for topic in names.TOPIC_TYPES:
        assert not topic.startswith("/") or topic == names.DIAGNOSTICS_TOPIC  # relative: resolved in the namespace
    assert len(names.IMU_TOPICS) == 13
    assert names.qualified(names.gesture_service("number_5")) == "/osor/gestures/number_5"
    assert names.qualified(names.JOINT_STATES_TOPIC, "left_hand") == "/left_hand/joint_states"
    assert names.qualified(names.DIAGNOSTICS_TOPIC, "left_hand") == "/diagnostics"


@pytest.mark.parametrize("namespace", ["", "/", "left hand", "/9hands", "/a//b", "/a__b", "/a/"])
def test_a_namespace_that_is_not_a_ros_namespace_is_refused(namespace):
    with pytest.raises(ValueError, match="is not a ROS namespace"):
        names.check_namespace(namespace)


def test_unknown_names_are_reported_with_the_valid_choices():
    try:
        layout.joint_index("elbow")
    except KeyError as error:
        assert "thumb_distal" in str(error)
    else:
        raise AssertionError("joint_index accepted an unknown joint")


def test_a_joints_angle_depends_only_on_its_coupled_chambers(hand_model, rng):
    """What the analysis relies on to run the hysteresis of only the chambers it needs."""
    pressure = rng.uniform(-50e3, 140e3, (20, NUM_CHAMBERS))
    angle = hand_model.equilibrium(pressure).angle_rad
    for joint in range(NUM_JOINTS):
        alone = np.zeros_like(pressure)
        chambers = list(coupled_chambers(joint))
        alone[:, chambers] = pressure[:, chambers]
        np.testing.assert_array_equal(hand_model.equilibrium(alone).angle_rad[:, joint], angle[:, joint])
    assert coupled_chambers(joint_index("index_distal")) == (joint_index("index_proximal"), joint_index("index_distal"))
    assert coupled_chambers(joint_index("left_palm")) == (joint_index("left_palm"),)
