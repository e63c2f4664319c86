"""Push-recovery strategies, for ablations of the paper's hierarchy.

* ``stabilizer``: the stabilizer alone. The virtual ZMP does not reach the desired
  model, so the plan never answers a push: the modified ZMP saturates at the
  support polygon's edge, and what it cannot absorb is lost (the ankle strategy).
  The planner still re-plans around where the feet actually landed (leg
  odometry), which a push can change by millimetres.
* ``zmp``: the paper's loop with footstep optimization off — the ZMP is
  re-planned, the footholds are the gait's.
* ``full``: the paper: stabilizer (36), model ZMP control (37) feeding the virtual
  ZMP to the desired model, and the simultaneous ZMP/footstep re-planning.
* ``timing``: beyond the paper, ``hip`` plus step timing: when the strict QP has no
  solution on the gait clock in force, the step in force is re-timed
  (``[planner] timing``; planner/README.md, "Step timing").
* ``timing+crossover``: ``timing`` plus crossover steps: when no clock has a solution,
  the landing may cross in front of or behind the stance foot (``[planner]
  crossover``; planner/README.md, "Crossover steps").
* ``hip``: beyond the paper, ``full`` plus the upper body's angular momentum on the
  whole-body robot: the trunk stores what a push gave beyond the reference's instead of
  handing it to the ground at once (:mod:`pushsim.stabilizer.hip`). The two-LIP model
  has no upper body: there it is ``full``.

* ``reach``: beyond the paper, ``full`` with the step region from the robot's legs
  (``[planner] step_region = "kinematic"``, :mod:`pushsim.sim.robot.step_region`)
  instead of the paper's 0.4 m octagon.
* ``fast``: beyond the paper, ``timing`` with swings re-timed down to 0.2 s instead of
  0.3 s (``[planner] min_swing = 0.2``; the swing's reachable box still bounds where the
  foot can land in the time), and only ever shortened (``speed_up_only``: IHMC's swing
  speed-up; on the robot a lengthened swing with a cut double support left the DCM
  inside the new stance foot, the lab notebook).
* ``all``: the fullest stack beyond the paper: ``timing+crossover`` with the kinematic
  step region (with the leg's reach at touch-down) and swings down to 0.2 s, only ever
  sped up, and on the robot the CoM's height held before the swing sole in the IK
  (``[controller] com_height_cost``, :func:`controller_layers`): a re-timed swing too
  fast for the leg lags its target instead of the IK lifting the body to follow it, a
  vault the stance leg then makes real (what each layer gains and costs, on the two-LIP
  model and on the robot: the lab notebook).
* ``capture``: beyond the paper, ``all`` with multi-step capture (``[planner]
  capture_steps = 2``): the landing after the next one changes too, on top of it
  (planner/README.md, "Multi-step capture"). It is not in ``all``: the two-LIP model
  gains with it in every quick test of IHMC's protocol, the robot loses outward (the lab
  notebook).

The layers beyond the paper stack: ``hip`` < ``timing`` < ``timing+crossover`` < ``all`` <
``capture``,
each with the ones before it (on the robot, step timing and crossover steps with the trunk
held upright survived less toward the stance side: the lab notebook).
"""

from __future__ import annotations

from typing import Any, Literal, get_args

from pushsim.sim.config.controller import WholeBodyParams, params_of
from pushsim.sim.config.scenario import Scenario

Strategy = Literal["stabilizer", "zmp", "full", "hip", "timing", "timing+crossover", "reach",
                   "fast", "all", "capture"]
STRATEGIES: tuple[str, ...] = get_args(Strategy)
FAST_SWING = 0.2  # [s] the shortest re-timed single support of fast and all
# the IK's CoM-height cost of all and capture: 5 x the soles' position cost (200), against
# the paper stack's 20 (pushsim.sim.robot.ik.WholeBodyIK)
HELD_HEIGHT_COST = 1000.0


def apply(scenario: Scenario, strategy: Strategy) -> tuple[Scenario, bool]:
    """The scenario as the strategy runs it, and whether the model ZMP control is on.

    Raises:
        ValueError: an unknown strategy.
    """
    if strategy not in STRATEGIES:
        raise ValueError(f"unknown strategy {strategy!r}; one of {', '.join(STRATEGIES)}")
    if strategy == "zmp":
        planner = scenario.planner.model_copy(update={"footstep_optimization": False})
        scenario = scenario.model_copy(update={"planner": planner})
    update: dict[str, object] = {}
    stack = ("all", "capture")  # every layer
    if strategy in ("timing", "timing+crossover", "fast", *stack):
        update |= {"timing": True, "crossover": strategy in ("timing+crossover", *stack)}
    if strategy in ("fast", *stack):
        update |= {"min_swing": FAST_SWING, "speed_up_only": True}
    if strategy in ("reach", *stack):
        update["step_region"] = "kinematic"
    if strategy == "capture":
        update["capture_steps"] = 2
    if update:
        planner = scenario.planner.model_copy(update=update)
        scenario = scenario.model_copy(update={"planner": planner})
    return scenario, strategy != "stabilizer"


def controller_layers(strategy: Strategy) -> dict[str, float]:
    """The whole-body controller's constants the strategy sets.

    A scenario's ``[controller]`` entries override them
    (:func:`pushsim.sim.config.controller.params_of`).
    """
    return {"com_height_cost": HELD_HEIGHT_COST} if strategy in ("all", "capture") else {}


def params_for(settings: Any, strategy: Strategy) -> WholeBodyParams:
    """The robot's constants in force under ``strategy``.

    The defaults, the strategy's own (:func:`controller_layers`, its hip strategy), and a
    scenario's ``[controller]`` entries (``settings``) over them.
    """
    return params_of(settings, upper_body(strategy), controller_layers(strategy))


def upper_body(strategy: Strategy) -> bool:
    """Whether the strategy turns the robot's trunk to store a push's angular momentum."""
    return strategy in ("hip", "timing", "timing+crossover", "fast", "all", "capture")
