"""``pushsim bench planner``: re-plan timing along a walking-in-place LIP run with pushes.

44 steps on the spot (36 s, a re-plan every 10 ms and at phase changes: about
3600 re-plans) with nine forward pushes at the start of single support, 5 to
45 N·s, so that the timing covers quiet re-plans, ZMP re-planning and footstep
changes. Reports the QP solve time (inside the solver call) and the whole
planner cycle (horizon build + assembly + update + solve + unpacking the plan).
"""

from __future__ import annotations

import os

import numpy as np

from pushsim.sim.lip import run_lip
from pushsim.sim.outputs.summary import _stats, cpu_model
from pushsim.sim.scenario import Gait, PlannerOptions, Push, Scenario

BENCH_IMPULSES = (5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0)  # [N·s]


def bench_scenario(solver: str = "daqp") -> Scenario:
    """44 steps in place with the nine pushes of BENCH_IMPULSES."""
    gait = Gait(steps=44)
    pushes = tuple(Push(t=gait.step_start(4 * (i + 1)) + gait.double_support_time, impulse=j)
                   for i, j in enumerate(BENCH_IMPULSES))
    return Scenario(name="bench_planner", duration=gait.step_start(44) + 1.0, gait=gait,
                    planner=PlannerOptions(solver=solver), push=pushes)


def bench_planner(solver: str = "daqp", progress=None) -> dict:
    """Run the benchmark; the dict has DESIGN.md's keys plus iterations and machine facts."""
    result = run_lip(bench_scenario(solver), progress=progress)
    rp = result.trace.replans
    status = [r[1] for r in rp]
    return {
        "solver": result.solver,
        "replans": len(rp),
        "qp_solve_ms": _stats([r[2] for r in rp]),
        "cycle_ms": _stats([r[3] for r in rp]),
        "iterations": _stats([r[4] for r in rp]),
        "failures": int(sum(s != "solved" for s in status)),
        "relaxed": int(sum(s == "relaxed" for s in status)),
        "kept_previous": int(sum(s == "failed" for s in status)),
        "fell": result.fell,
        "cpu": cpu_model(),
        "cores": _cores(),
        "impulses": list(BENCH_IMPULSES),
        "wall_time_s": round(result.wall_time, 2),
        "first_solve_ms": round(float(np.asarray([r[2] for r in rp[:1]]).sum()), 3),
    }


def _cores() -> int:
    return os.cpu_count() or 0
