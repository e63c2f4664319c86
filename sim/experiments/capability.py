"""Capability: by bisection, the largest push at the start of single support a model survives.

The base gait is walking on the spot (the paper's timing); the push comes at the
start of single support of step ``step`` and the run goes on for ``after``
seconds, long enough for an uncaptured DCM to diverge past the fall criterion.
Survival is assumed monotone in the impulse (bisection); each probe is a full
run, listed in the result so that a reader can see the bracket close.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

from pushsim.planner.limits import Limits
from pushsim.sim.config import bounds
from pushsim.sim.config.scenario import (
    Gait,
    Model,
    PlannerOptions,
    Preset,
    Profile,
    Push,
    RobotSettings,
    Scenario,
)
from pushsim.sim.config.strategy import Strategy
from pushsim.sim.robot.model import MASS


class Capability(NamedTuple):
    """A bisection's result."""

    survived: float  # [N·s] largest impulse survived
    failed: float  # [N·s] smallest impulse that failed (bracket top)
    probes: list  # [(impulse, survived)]
    limits: Limits  # the LIP's kick bounds for this direction (direction_limits)
    mass: float


DURATION = 0.05  # [s] of the half-sine push, unless a peak force is given


def make_push(t: float, impulse: float, direction=(1.0, 0.0, 0.0),
              peak: float | None = None, profile: Profile = "half_sine") -> Push:
    """A push of ``profile``: 50 ms long, or as long as ``peak`` [N] needs (rigid-bar pushes).

    With ``peak``, the duration is ``pi * impulse / (2 * peak)``, but never shorter than
    the shortest push a scenario allows (one physics step, ``bounds.PUSH_DURATION``): a
    small probe of a bisection then peaks below ``peak``, rather than being refused.
    """
    if peak is None:
        return Push(t=t, impulse=impulse, duration=DURATION, direction=direction,
                    profile=profile)
    length = impulse / peak if profile == "constant" else math.pi * impulse / (2.0 * peak)
    if length < bounds.PUSH_DURATION[0]:
        return Push(t=t, impulse=impulse, duration=bounds.PUSH_DURATION[0], direction=direction,
                    profile=profile)
    return Push(t=t, impulse=impulse, peak_force=peak, direction=direction, profile=profile)


def base_scenario(direction=(1.0, 0.0, 0.0), footsteps: bool = True, step: int = 4,
                  after: float = 4.0, impulse: float = 1.0, robot: Preset = "ideal"
                  ) -> tuple[Scenario, float]:
    """Walking in place with one push at the start of single support of ``step``.

    ``robot``: the robot preset ([robot] preset; :mod:`pushsim.sim.robot.realism`).
    """
    gait = Gait()
    t_push = gait.time_in(step, 0.0)  # the start of single support (Gait.time_in)
    sc = Scenario(name="capability", duration=t_push + after, gait=gait,
                  planner=PlannerOptions(footstep_optimization=footsteps),
                  push=(make_push(t_push, impulse, direction),),
                  robot=RobotSettings(preset=robot))
    return sc, t_push


def bisect(survives: Callable[[float], bool], lo: float = 0.0, hi: float = 120.0,
           tol: float = 0.5, progress: Callable[[float, bool], None] | None = None,
           guess: float | None = None) -> tuple[float, float, list]:
    """Bracket [survived, failed] of width <= tol; ``hi`` is raised until a probe fails.

    ``guess`` (in (lo, hi)): a likely survived impulse, probed first; if it survives the
    bracket starts at [guess, hi], else at [lo, guess] (one probe instead of several
    when the guess is close, as a cell's neighbour or its LIP bound gives it).
    """
    probes = []

    def probe(j: float) -> bool:
        ok = survives(j)
        probes.append((j, ok))  # exact: near a robot's limit 1e-5 N*s flips a verdict
        if progress is not None:
            progress(j, ok)
        return ok

    if guess is not None and lo < guess < hi:
        step = 4.0 * tol  # expect the threshold within a few tol of a good guess
        if probe(guess):
            lo, hi = guess, guess + step
            while probe(hi):
                lo, step = hi, 2.0 * step
                hi = lo + step
        else:
            hi, cand = guess, guess - step
            while cand > lo and not probe(cand):
                hi, step = cand, 2.0 * step
                cand = hi - step
            lo = max(lo, cand)
    else:
        while probe(hi):
            lo, hi = hi, 2.0 * hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if probe(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi, probes


def _runner(model: Model, shadows: bool, strategy: Strategy = "full"):
    """A function (scenario, pushes) -> RunResult for the model, and the model's mass.

    The whole-body runs use the lockstep planner process: its shadows (``shadows``,
    for responses) are exact copies of the run (:mod:`pushsim.sim.planning.planner_process`).
    """
    if model == "lip":
        from pushsim.sim.plants.lip import LipParams, run_lip

        return (lambda sc, pushes: run_lip(sc, LipParams(), pushes=pushes, shadows=shadows,
                                           strategy=strategy)), LipParams().mass

    from pushsim.sim.plants.wholebody import run_mujoco

    def run(sc, pushes):
        return run_mujoco(sc.model_copy(update={"push": pushes}), shadows=shadows,
                          strategy=strategy)

    return run, MASS


def capability(model: Model = "lip", direction=(1.0, 0.0, 0.0), strategy: Strategy = "full",
               tol: float = 0.5, progress=None, peak: float | None = None,
               robot: Preset = "ideal", profile: Profile = "half_sine") -> Capability:
    """Bisection on the two-LIP model ("lip") or the whole-body robot ("mujoco").

    ``strategy``: the paper's ("full") or an ablation (:mod:`pushsim.sim.config.strategy`);
    ``robot``: the robot preset (:mod:`pushsim.sim.robot.realism`; the two-LIP model is ideal).
    """
    run, mass = _runner(model, shadows=False, strategy=strategy)
    base, t_push = base_scenario(direction, robot=robot)

    def survives(j: float) -> bool:
        return not run(base, (make_push(t_push, j, direction, peak, profile),)).fell

    lo, hi, probes = bisect(survives, hi=120.0 if model == "lip" else 60.0, tol=tol,
                            progress=progress)
    return Capability(lo, hi, probes, direction_limits(base, t_push, direction, strategy), mass)


def direction_limits(scenario: Scenario, t_push: float, direction,
                     strategy: Strategy = "full") -> Limits:
    """The LIP's kick bounds [N·s] of a push along ``direction`` at ``t_push``.

    Forward from the start of single support walking in place these are the closed
    forms of :func:`pushsim.planner.limits.forward_push_limits` with the planner's step
    region; any other direction or phase, :func:`pushsim.planner.limits.gait_bounds`
    from the state the two-LIP model walks into unpushed, in the strategy's step region.
    """
    from pushsim.planner.limits import gait_bounds
    from pushsim.sim.config.gait import step_limits
    from pushsim.sim.config.strategy import apply
    from pushsim.sim.experiments.probe import LipSnapshot
    from pushsim.sim.plants.lip import LipParams

    snap = LipSnapshot(scenario.replace(push=[]), "full", t_push)
    xi0, feet, _ = snap.state()
    return gait_bounds(MASS, LipParams().omega, snap.timing, t_push, feet, xi0,
                       direction[:2], **step_limits(apply(scenario, strategy)[0]))


class Regimes(NamedTuple):
    """Impulses [N·s] where the response changes: none -> zmp and zmp -> footstep."""

    zmp: tuple[float, float]  # (largest "none", smallest "zmp" or more)
    footstep: tuple[float, float]  # (largest below "footstep", smallest "footstep")
    probes: list


def regimes(model: Model = "lip", direction=(1.0, 0.0, 0.0), tol: float = 0.25,
            progress=None, peak: float | None = None, robot: Preset = "ideal",
            profile: Profile = "half_sine") -> Regimes:
    """Bisect the response thresholds of a push at the start of single support."""
    from pushsim.sim.outputs.summary import push_response

    run, _ = _runner(model, shadows=True)
    base, t_push = base_scenario(direction, True, robot=robot)
    rank = {"none": 0, "zmp": 1, "footstep": 2}
    probes: list = []

    def response(j: float) -> int:
        push = make_push(t_push, j, direction, peak, profile)
        r = push_response(run(base, (push,)).trace, 0, push, base.gait.step_time)["response"]
        probes.append((j, r))
        if progress is not None:
            progress(j, r)
        return rank[r]

    def threshold(level: int, lo: float, hi: float) -> tuple[float, float]:
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            if response(mid) >= level:
                hi = mid
            else:
                lo = mid
        return lo, hi

    zmp = threshold(1, 0.0, 60.0)
    step = threshold(2, zmp[0], 60.0)
    return Regimes(zmp, step, probes)

