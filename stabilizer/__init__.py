"""The stabilizer: every law from (plan, measured state) to foot poses.

* :mod:`.laws`: the inclination-error controller (36), saturation, the model ZMP /
  virtual ZMP (37) and its prediction for the planner (38); the LIP step;
* :mod:`.distribution`: the modified ZMP as per-foot CoP targets;
* :mod:`.ankle`: ankle damping control, a loaded foot tilted until its CoP follows;
* :mod:`.force_difference`: foot force difference control, the load split between
  the feet in double support.

May import :mod:`pushsim.planner` types, never :mod:`pushsim.sim`; no MuJoCo.
"""

from pushsim.stabilizer.ankle import FootCompliance, FootWrench
from pushsim.stabilizer.distribution import Split, distribute
from pushsim.stabilizer.force_difference import ForceDifference
from pushsim.stabilizer.laws import Gains, LipState, Output, lip_step, stabilize

__all__ = ["FootCompliance", "FootWrench", "ForceDifference", "Gains", "LipState", "Output",
           "Split", "distribute", "lip_step", "stabilize"]
