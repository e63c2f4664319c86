"""A scenario as the planner's inputs: its gait clock and its planner options.

Both plants and the experiments build the planner's :class:`~pushsim.planner.gait.Timing`
and :class:`~pushsim.planner.planner.Options` from a scenario here, so that the same
scenario always means the same plan.
"""

from __future__ import annotations

from typing import TypedDict

from pushsim.planner.gait import LEFT, RIGHT, Command, Timing
from pushsim.planner.planner import Options
from pushsim.sim.config.scenario import Scenario


def timing_of(scenario: Scenario) -> Timing:
    """The scenario's [gait] as the planner's gait clock."""
    g = scenario.gait
    return Timing(start=g.start, step_time=g.step_time,
                  double_support_time=g.double_support_time,
                  first_swing=LEFT if g.first_swing == "left" else RIGHT, steps=g.steps,
                  commands=tuple(Command(c.t, c.vx, c.vy, c.yaw_rate) for c in g.commands))


def options_of(scenario: Scenario, omega: float, **overrides) -> Options:
    """The scenario's [planner] as planner options (``overrides`` replace fields).

    ``step_region = "kinematic"`` takes the region from the robot's legs
    (:func:`pushsim.sim.robot.step_region.step_reach`); ``"paper"`` keeps the planner's.
    """
    p = scenario.planner
    if p.step_region == "kinematic":
        from pushsim.sim.robot.step_region import step_reach

        reach = step_reach()
        overrides = {"max_reach": reach.max_reach, "reach_center": reach.center,
                     "leg_reach": reach.reach, "hip_offset": 0.5 * reach.spacing, **overrides}
    return Options(omega=omega, footstep_optimization=p.footstep_optimization,
                   degree=p.degree, pieces_per_step=p.pieces_per_step,
                   horizon_steps=p.horizon_steps, mu=p.mu, epsilon=p.epsilon,
                   solver=p.solver, timing=p.timing,
                   min_swing=p.min_swing, max_swing=p.max_swing,
                   min_double_support=p.min_double_support,
                   speed_up_only=p.speed_up_only, crossover=p.crossover,
                   crossover_clearance=p.crossover_clearance,
                   max_crossing=p.max_crossing,
                   capture_steps=p.capture_steps)._replace(**overrides)


class StepLimits(TypedDict):
    """A step region, as :func:`pushsim.planner.limits.gait_bounds`'s keywords [m]."""

    max_reach: float
    min_lateral: float
    center: float


def step_limits(scenario: Scenario) -> StepLimits:
    """The scenario's step region as :func:`pushsim.planner.limits.gait_bounds` takes it.

    The same region the planner plans in (:func:`options_of`), so that a bound and the
    plan agree on where a landing may be.
    """
    op = options_of(scenario, 1.0)  # omega does not matter for the region
    return StepLimits(max_reach=op.max_reach, min_lateral=op.min_lateral,
                      center=op.reach_center)
