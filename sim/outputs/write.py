"""A finished run's folder: run.rrd, summary.json, figures/, trace.npz, scenario.json.

What ``pushsim run`` and ``pushsim.run`` write, in this order: the Rerun log first
(its time counts in the summary's ``wall_time``, as logging is part of a run's
cost), then the summary, the figures, the trace and the scenario as run. The video,
when asked for, comes after all of them (:mod:`pushsim.sim.outputs.video`).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from pushsim.sim.config.scenario import Model, Scenario
from pushsim.sim.config.strategy import Strategy
from pushsim.sim.outputs.fall import analyse
from pushsim.sim.outputs.figures import write_figures
from pushsim.sim.outputs.records import save_trace
from pushsim.sim.outputs.summary import build_summary, write_summary
from pushsim.sim.plants.plant import RunResult
from pushsim.sim.plants.spool import release


def records_of(result: RunResult) -> list:
    """Every per-tick record array of a run (what :func:`release` hands back)."""
    out = [v for v in result.trace if isinstance(v, np.ndarray)]
    wb = result.wholebody
    if wb is not None:
        out += [v for v in wb if isinstance(v, np.ndarray)]
        out += [v for v in wb.health if isinstance(v, np.ndarray)]
        out += [a for a in wb.qpos if isinstance(a, np.ndarray)]
    return out


def as_run(scenario: Scenario, result: RunResult) -> Scenario:
    """``scenario`` with its pushes as ``result`` ran them (robot-clock pushes' starts)."""
    if result.pushes is None or list(result.pushes) == list(scenario.push):
        return scenario
    return scenario.model_copy(update={"push": type(scenario.push)(result.pushes)})


def write_run(out: Path, scenario: Scenario, model: Model, strategy: Strategy, result: RunResult,
              wall0: float, log: bool = True) -> tuple[dict, dict]:
    """Write the folder; returns (the summary, the written files by kind).

    Args:
        out: The folder (created).
        scenario: The scenario run (its robot-clock pushes are written as the run
            started them, ``RunResult.pushes``).
        model: "mujoco" or "lip".
        strategy: The run's strategy.
        result: The run.
        wall0: ``time.perf_counter()`` at the run's start (for ``wall_time``).
        log: Write run.rrd (whole-body runs only).
    """
    scenario = as_run(scenario, result)
    out.mkdir(parents=True, exist_ok=True)
    files: dict = {"rrd": None}
    wb = result.wholebody
    records = records_of(result)  # on disk for a long run: each stage hands back its pages
    analysis = analyse(result, scenario, strategy=strategy)  # into run.rrd and summary.json
    release(*records)
    if wb is not None and log:
        from pushsim.sim.outputs.rerun_log import write_rrd
        from pushsim.sim.robot.realism import plant_model

        files["rrd"] = write_rrd(out / "run.rrd", scenario, plant_model(scenario), result.trace, wb,
                                 analysis)
    wall = time.perf_counter() - wall0 if wb is not None else result.wall_time
    summary = build_summary(scenario, model, result, wall, strategy, analysis)
    release(*records)
    files["summary"] = out / "summary.json"
    write_summary(summary, files["summary"])
    measured = None if wb is None else wb.p_meas
    files["figures"] = write_figures(result.trace, scenario, out / "figures", model, measured)
    release(*records)
    files["trace"] = save_trace(out / "trace.npz", result.trace, wb)
    files["scenario"] = out / "scenario.json"
    files["scenario"].write_text(scenario.model_dump_json(indent=2) + "\n")
    return summary, files
