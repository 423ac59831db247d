"""osor_actuator: the AOB chamber model of the OSOR hand, shared by the simulator and the gesture planner.

* ``geometry``, ``chamber``: one family of AOB chambers (AOB-S or AOB-D) as a vectorised bank:
  volume, strain energy, closed-form inverse, bracketed forward solve (the exact reference path).
* ``hand``: the 12 chambers composed (AOB-H fingers with chamber coupling, palms), exact
  equilibrium, closed-form coupled inverse, line volumes; ``blocked``: fingertip blocked force.
* ``fast``: the tabulated fast path the simulator runs at 1 kHz; ``tables``: its building blocks.
* ``hysteresis``: the Prandtl-Ishlinskii play operator on chamber pressure.
* ``model_config``: building all of it from ``config/actuators.yaml``.

Pure numpy, SI units inside; docs/model.md states the conventions and the deviations from the
design reference.
"""

from .fast import FastHand
from .hand import HandModel, HandSolution
from .model_config import load_fast_path_settings, load_hand_model, load_hysteresis

__all__ = ["FastHand", "HandModel", "HandSolution", "load_fast_path_settings", "load_hand_model", "load_hysteresis"]
