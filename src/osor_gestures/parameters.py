"""The parameters of the gesture node and of the demo (README: "Parameters"); pure, so that ``osor
up`` checks a configuration before anything starts."""

from __future__ import annotations

from osor_config.parameters import ParameterSpec

GESTURE_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("transition_time_s", 0.6, "time to ramp pressures to a new gesture (s)", 0.0, 10.0),
    ParameterSpec("command_rate_hz", 50.0, "pressure command rate during a transition (Hz)", 1.0, 500.0),
)

#: The demo's default sequence: the Chinese number gestures, then the hand relaxes.
DEFAULT_SEQUENCE = (*(f"number_{digit}" for digit in range(10)), "relax")

DEMO_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("sequence", DEFAULT_SEQUENCE, "gestures to show, in order"),
    ParameterSpec("hold_time_s", 1.2, "time each gesture is held (s)", 0.1, 60.0),
    ParameterSpec("retry_time_s", 10.0, "how long a refused gesture call is retried (s)", 0.0, 120.0),
)
