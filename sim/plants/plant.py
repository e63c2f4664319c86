"""What the two plants share: one entry point, :func:`simulate`, and a run's records.

Two plants run a scenario behind one interface, :func:`simulate`:

* ``"lip"``: the paper's Fig. 5 error model, a desired and a pushed actual LIP
  (:func:`pushsim.sim.plants.lip.run_lip`), seconds per run;
* ``"mujoco"``: the 33-DoF robot in MuJoCo with its sensors, stabilizer, IK and the
  planner in its own process (:func:`pushsim.sim.plants.wholebody.run_mujoco`).

Both return a :class:`RunResult` whose :class:`Trace` has the same fields, so the
summary, the figures and the experiments read either; the whole-body run adds its
own records in ``RunResult.wholebody``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple, get_args

import numpy as np

from pushsim.planner.gait import Timing
from pushsim.sim.config.scenario import Model, Push, Scenario
from pushsim.sim.config.strategy import Strategy
from pushsim.sim.planning.runlog import PlanLog, ReplanLog

MODELS: tuple[str, ...] = get_args(Model)


class Trace(NamedTuple):
    """Per-tick and per-re-plan records of a run (arrays; what figures and summaries read)."""

    t: np.ndarray  # (N,)
    force: np.ndarray  # (N, 3) push force [N]
    p_ref: np.ndarray  # (N, 2) ZMP reference of the plan in force
    p_mod: np.ndarray  # (N, 2) modified ZMP, saturated (actual LIP's ZMP)
    virt: np.ndarray  # (N, 2) virtual ZMP (37)
    dx: np.ndarray  # (N, 2) Delta x = x_des - x_act
    xi_act: np.ndarray  # (N, 2)
    xi_des: np.ndarray  # (N, 2)
    feet: np.ndarray  # (N, 2, 2) left/right ankle points
    delta: np.ndarray  # (N, 2) footstep change of the plan in force
    replans: ReplanLog  # every re-plan's Replan(t, status, solve_ms, cycle_ms, iterations)
    plans: PlanLog  # (t, PlanRecord) of every accepted plan, its footsteps (for responses)
    shadows: dict  # push index -> (t, p_ref, plans) of the unperturbed continuation


class RunResult(NamedTuple):
    """A finished run: its trace and verdict (``wholebody``: the robot's own records)."""

    trace: Trace
    fell: bool
    fall_time: float | None
    fall_reason: str | None
    steps_taken: int
    wall_time: float
    solver: str
    mass: float
    wholebody: Any = None  # pushsim.sim.plants.wholebody.WholeBodyTrace on the robot, else None
    timing: Timing | None = None  # the gait clock as it ran, re-times included (None: scenario)
    controller: dict | None = None  # the robot's controller constants in force (as_dict)
    pushes: list[Push] | None = None  # the pushes as run (robot-clock starts; None: the scenario's)


def simulate(scenario: Scenario, model: Model = "mujoco", strategy: Strategy = "full",
             progress: Callable[[float], None] | None = None, shadows: bool = True,
             **options: Any) -> RunResult:
    """Run ``scenario`` on a plant; ``options`` go to that plant's run function.

    Raises:
        ValueError: An unknown model or strategy.
    """
    if model == "lip":
        from pushsim.sim.plants.lip import run_lip

        return run_lip(scenario, progress=progress, shadows=shadows, strategy=strategy,
                       **options)
    if model == "mujoco":
        from pushsim.sim.plants.wholebody import run_mujoco

        return run_mujoco(scenario, progress=progress, shadows=shadows, strategy=strategy,
                          **options)
    raise ValueError(f"unknown model {model!r}; one of {', '.join(MODELS)}")
