"""The parameters of the gesture node and of the demo (README: "Parameters"); pure, so that ``osor
up`` checks a configuration before anything starts."""

from __future__ import annotations

from osor_config.parameters import ParameterSpec, name_indices
from osor_msgs_py.layout import JOINT_NAMES

GESTURE_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("transition_time_s", 0.6, "time to ramp pressures to a new gesture (s)", 0.0, 10.0),
    ParameterSpec("command_rate_hz", 50.0, "pressure command rate while a gesture moves or is held (Hz)", 1.0, 500.0),
    ParameterSpec("closed_loop", True, "trim the pressures from the measured joint angles"),
    ParameterSpec("tolerance_deg", 1.5, "a targeted joint this close to its target has reached it (deg)", 0.1, 20.0),
    ParameterSpec("settle_timeout_s", 3.0, "after the transition, how long a move may take to settle (s)", 0.1, 60.0),
    ParameterSpec(
        "actuator_calibration_file", "", "actuator parameters fitted by osor calibrate --actuators (empty: nominal)"
    ),
    ParameterSpec(
        "inactive_joints", "", "joints held vented (comma-separated names; a scene sets them): 0 kPa, never targeted"
    ),
)


def joint_indices(names: str) -> tuple[int, ...]:
    """The joints of ``inactive_joints`` (comma-separated names; empty: none)."""
    return name_indices(names, JOINT_NAMES, "inactive_joints", "joint")


#: The demo's default sequence: the Chinese number gestures, then the hand relaxes.
DEFAULT_SEQUENCE = (*(f"number_{digit}" for digit in range(10)), "relax")

DEMO_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("sequence", DEFAULT_SEQUENCE, "gestures to show, in order"),
    ParameterSpec("hold_time_s", 0.5, "time each gesture is held once it has settled (s)", 0.0, 60.0),
    ParameterSpec("retry_time_s", 10.0, "how long a refused gesture call is retried (s)", 0.0, 120.0),
    ParameterSpec("answer_timeout_s", 30.0, "a gesture call unanswered this long is sent once more (s)", 1.0, 600.0),
)
