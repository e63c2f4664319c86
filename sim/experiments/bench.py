"""``pushsim bench planner`` and ``pushsim bench sim``: the planner's and the loop's timing.

``bench planner``: re-plan timing along two LIP runs with pushes.

44 steps on the spot (36 s, a re-plan every 10 ms and at phase changes: about
3600 re-plans) with nine forward pushes at the start of single support, 5 to
45 N·s, so that the timing covers quiet re-plans, ZMP re-planning and footstep
changes; then 20 steps forward at 0.3 m/s with forward pushes of 20 and 35 N·s at the
start of single support (a strong push while walking), reported together and alone.
Reports the QP solve time (inside the solver call) and the whole planner cycle (horizon
build + assembly + update + solve + unpacking the plan). Both runs go to one spawned
worker with single-threaded BLAS, as the planner process plans
(:func:`pushsim.sim.planning.planner_process.one_blas_thread`): in the calling process OpenBLAS's
thread pool spins on the second core between the planner's mid-sized products (the QP's
reduction), so the figures were of a planner the system does not run. Here, run after run:
cycle median 1.107 -> 0.930 ms, walking 3.296 -> 2.602 ms, CPU time 59 -> 38 s.

``strategy="timing"`` runs it with step timing on (``[planner] timing``), 12 steps
longer, with three more pushes (TIMING_IMPULSES) that fixed timing cannot survive, and also
reports the re-timed clocks tried per re-plan (``candidates``): the search runs only
when the strict QP has no solution, so most re-plans try none.
"""

from __future__ import annotations

import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Callable, NamedTuple, TypeVar

import numpy as np

from pushsim.sim.config.scenario import Command, Gait, PlannerOptions, Push, Scenario, Solver
from pushsim.sim.outputs.summary import _stats, cpu_model
from pushsim.sim.planning.planner_process import one_blas_thread
from pushsim.sim.plants.lip import run_lip

T = TypeVar("T")

BENCH_IMPULSES = (5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0)  # [N·s]
# walking at WALK_SPEED: forward pushes at the start of single support of steps 8 and 14
# (a case seen once: 20 N·s at 0.3 m/s once took 7455 QP iterations), re-plans added
WALK_IMPULSES = (20.0, 35.0)  # [N·s]
WALK_SPEED = 0.3  # [m/s]
WALK_STEPS = 20


TIMING_IMPULSES = (55.0, 65.0, 75.0)  # [N·s] beyond fixed timing's 62.8: only re-timing saves
BENCH_STRATEGIES = ("full", "timing")


def bench_scenario(solver: Solver = "daqp", strategy: str = "full") -> Scenario:
    """44 steps in place with the nine pushes of BENCH_IMPULSES (timing: 56, and three more).

    Raises:
        ValueError: a strategy not in BENCH_STRATEGIES.
    """
    if strategy not in BENCH_STRATEGIES:
        raise ValueError(f"bench planner: strategy one of {', '.join(BENCH_STRATEGIES)}, "
                         f"not {strategy!r}")
    impulses = BENCH_IMPULSES + (TIMING_IMPULSES if strategy == "timing" else ())
    steps = 4 * len(impulses) + 8
    gait = Gait(steps=steps)
    pushes = _at_single_support(gait, [4 * (i + 1) for i in range(len(impulses))], impulses)
    return Scenario(name="bench_planner", duration=gait.step_start(steps) + 1.0, gait=gait,
                    planner=PlannerOptions(solver=solver, timing=strategy == "timing"),
                    push=pushes)


def _at_single_support(gait: Gait, steps, impulses) -> tuple[Push, ...]:
    """Forward pushes of ``impulses`` [N·s] at the start of single support of ``steps``."""
    return tuple(Push(t=gait.step_start(k) + gait.double_support_time, impulse=j)
                 for k, j in zip(steps, impulses, strict=True))


def _forward(steps: int) -> Gait:
    """``steps`` steps forward at WALK_SPEED."""
    return Gait(steps=steps, commands=(Command(t=0.0, vx=WALK_SPEED),))


def walk_scenario(solver: Solver = "daqp", strategy: str = "full") -> Scenario:
    """WALK_STEPS steps forward at WALK_SPEED with the pushes of WALK_IMPULSES."""
    gait = _forward(WALK_STEPS)
    return Scenario(name="bench_planner_walk", duration=gait.step_start(WALK_STEPS) + 1.0,
                    gait=gait, planner=PlannerOptions(solver=solver,
                                                      timing=strategy == "timing"),
                    push=_at_single_support(gait, (8, 14), WALK_IMPULSES))


class _Runs(NamedTuple):
    """What the benchmark reads of one LIP run (what its worker sends back)."""

    replans: list
    fell: bool
    wall_time: float
    retimed_steps: int
    solver: str


def on_one_blas_thread(fn: Callable[..., T], *args: Any) -> T:
    """``fn(*args)`` in a spawned worker whose BLAS runs on one thread (module docstring)."""
    with one_blas_thread(), ProcessPoolExecutor(1, mp_context=get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


def _lip_runs(scenarios: tuple[Scenario, ...]) -> list[_Runs]:
    """The benchmark's LIP runs, in order (in the worker of :func:`bench_planner`)."""
    out = []
    for sc in scenarios:
        r = run_lip(sc)
        out.append(_Runs(list(r.trace.replans), r.fell, r.wall_time,
                         len(r.timing.retimes) if r.timing is not None else 0, r.solver))
    return out


def bench_planner(solver: Solver = "daqp", strategy: str = "full") -> dict:
    """Run the benchmark; the dict has summary.json's planner keys, iterations, machine facts.

    Two LIP runs, their re-plans together: :func:`bench_scenario` (on the spot) and
    :func:`walk_scenario` (strong pushes while walking, also reported alone, ``walking``),
    in one worker on one BLAS thread (module docstring).
    """
    scenario, walk = bench_scenario(solver, strategy), walk_scenario(solver, strategy)
    result, walked = on_one_blas_thread(_lip_runs, (scenario, walk))
    wr = walked.replans
    rp = [*result.replans, *wr]
    status = [r[1] for r in rp]
    tried = [r.candidates for r in rp]
    searched = [r for r in rp if r.candidates]
    return {
        "solver": result.solver,
        "strategy": strategy,
        "replans": len(rp),
        "qp_solve_ms": _stats([r[2] for r in rp]),
        "cycle_ms": _stats([r[3] for r in rp]),
        "iterations": _stats([r[4] for r in rp]),
        "failures": int(sum(s != "solved" for s in status)),
        "relaxed": int(sum(s == "relaxed" for s in status)),
        "kept_previous": int(sum(s == "failed" for s in status)),
        "capped": int(sum(r.capped > 0 for r in rp)),  # re-plans with a solve at its limit
        "fell": result.fell or walked.fell,
        "cpu": cpu_model(),
        "cores": _cores(),
        "impulses": [p.impulse for p in scenario.push],
        "walking": {"speed": WALK_SPEED, "impulses": [p.impulse for p in walk.push],
                    "replans": len(wr), "qp_solve_ms": _stats([r[2] for r in wr]),
                    "cycle_ms": _stats([r[3] for r in wr]),
                    "iterations": _stats([r[4] for r in wr]), "fell": walked.fell,
                    "failures": int(sum(r[1] != "solved" for r in wr))},
        "wall_time_s": round(result.wall_time + walked.wall_time, 2),
        "first_solve_ms": round(float(np.asarray([r[2] for r in rp[:1]]).sum()), 3),
        "candidates": {**_stats(tried), "mean": round(float(np.mean(tried)), 4) if tried else 0.0},
        "searched": len(searched),  # re-plans that tried re-timed clocks
        "cycle_ms_searched": _stats([r.cycle_ms for r in searched]),
        "retimed_steps": result.retimed_steps,
    }


def _cores() -> int:
    return os.cpu_count() or 0


SIM_STEPS = 10  # [steps] of walking forward in ``bench sim`` (8.5 s)
SIM_PUSH = (6, 20.0)  # (step, N·s): a forward push at the start of its single support


def sim_scenario() -> Scenario:
    """``bench sim``'s run: SIM_STEPS steps forward at WALK_SPEED, pushed (SIM_PUSH)."""
    gait = _forward(SIM_STEPS)
    return Scenario(name="bench_sim", duration=gait.step_start(SIM_STEPS) + 1.0, gait=gait,
                    push=_at_single_support(gait, SIM_PUSH[:1], SIM_PUSH[1:]))


def bare_physics_time(duration: float) -> float:
    """Wall time [s] of ``duration`` of bare MuJoCo physics.

    The robot stands on its position servos at home; mj_step only (no controller, sensors
    or records).
    """
    import mujoco

    from pushsim.sim.robot.model import home_data, load_model

    model = load_model()
    data = home_data(model)
    data.ctrl[:] = data.qpos[7:]
    n = int(round(duration / model.opt.timestep))
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    return time.perf_counter() - t0


def bench_sim() -> dict:
    """The whole-body loop against bare physics, in one process, one after the other.

    The run walks forward at 0.3 m/s and takes a 20 N·s push (:func:`sim_scenario`): its
    shadow included, as ``pushsim run`` makes it.

    ``rtf``: simulated / wall time of the whole run as ``pushsim run`` makes it (lockstep
    planner process, the run folder with run.rrd written); ``physics_rtf``: the same for
    bare physics (:func:`bare_physics_time`). Their ratio is the figure to track: both
    move with the machine, the ratio much less. ``tick_ms``: the control tick (sensors,
    estimator, stabilizer, IK); ``planner_wait_ms``: what the controller spent sending
    requests and waiting for plans, in all and per control tick.
    """
    from pushsim.sim.outputs.write import write_run
    from pushsim.sim.plants.wholebody import run_mujoco

    sc = sim_scenario()
    physics = bare_physics_time(sc.duration)
    wall0 = time.perf_counter()
    result = run_mujoco(sc)
    loop = time.perf_counter() - wall0
    with tempfile.TemporaryDirectory() as tmp:
        write_run(Path(tmp), sc, "mujoco", "full", result, wall0, log=True)
    wall = time.perf_counter() - wall0
    wb = result.wholebody
    ticks = max(len(wb.tick_ms), 1)
    rtf, physics_rtf = sc.duration / wall, sc.duration / physics
    return {
        "rtf": round(rtf, 4),
        "physics_rtf": round(physics_rtf, 4),
        "ratio": round(rtf / physics_rtf, 4),
        "tick_ms": _stats(wb.tick_ms),
        "planner_wait_ms": {"total": round(1e3 * wb.planner_wait, 2),
                            "per_tick": round(1e3 * wb.planner_wait / ticks, 4)},
        "sim_time_s": sc.duration,
        "wall_time_s": round(wall, 2),
        "loop_s": round(loop, 2),
        "log_s": round(wall - loop, 2),
        "physics_s": round(physics, 2),
        "fell": result.fell,
        "cpu": cpu_model(),
        "cores": _cores(),
    }
