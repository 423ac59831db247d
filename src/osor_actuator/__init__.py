"""osor_actuator: how chamber pressure moves each joint, shared by the simulator and the gesture planner.

Today this is a quasi-static, strictly monotone pressure -> angle response per joint, tabulated from
knots in ``config/actuators.yaml``; the AOB chamber model (docs/model.md, issue 3) will generate
those tables instead of hand-entered knots, behind the same interface.
"""

from .response import ActuatorResponse, load_actuator_response

__all__ = ["ActuatorResponse", "load_actuator_response"]
