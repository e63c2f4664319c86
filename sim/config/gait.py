"""A scenario as the planner's inputs: its gait clock and its planner options.

Both plants and the experiments build the planner's :class:`~pushsim.planner.gait.Timing`
and :class:`~pushsim.planner.planner.Options` from a scenario here, so that the same
scenario always means the same plan.
"""

from __future__ import annotations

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
    """The scenario's [planner] as planner options (``overrides`` replace fields)."""
    p = scenario.planner
    return Options(omega=omega, footstep_optimization=p.footstep_optimization,
                   degree=p.degree, pieces_per_step=p.pieces_per_step,
                   horizon_steps=p.horizon_steps, mu=p.mu, epsilon=p.epsilon,
                   solver=p.solver, timing=p.timing,
                   min_swing=p.min_swing, max_swing=p.max_swing,
                   min_double_support=p.min_double_support, crossover=p.crossover,
                   crossover_clearance=p.crossover_clearance,
                   max_crossing=p.max_crossing)._replace(**overrides)
