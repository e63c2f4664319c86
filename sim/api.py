"""The Python API: :func:`run` and :func:`load_scenario`, re-exported by ``pushsim``.

A run from code is what ``pushsim run`` does, returned instead of printed::

    import pushsim

    result = pushsim.run("paper_fig7", log=False)   # built-in name, TOML path or Scenario
    result.fell, result["pushes"][8]["response"]       # the summary, read like a dict
    result.trace.p_ref                              # (N, 2) arrays, pushsim.sim.plants.plant.Trace
    result.out                                         # runs/paper_fig7/, what was written

    sc = pushsim.load_scenario("walk_in_place").with_push(t=12.0, impulse=20.0)
    pushsim.run(sc, model="lip", out="runs/mine")

Scenarios built in code are validated as TOML files are (:class:`ScenarioError`,
one ``source: field: problem`` line each).

The whole-body robot's planner runs in its own process, started with ``spawn``:
the child re-imports the script that called :func:`run`. A script must therefore
call it under ``if __name__ == "__main__":`` (notebooks and ``python -c`` need
nothing). Without the guard the run stops at once with :class:`SpawnGuardError`,
which says so; it never hangs. ``planner="inprocess"`` needs no guard.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any, TypeAlias

from pushsim.sim.config.resources import builtin_scenarios as _builtin_paths
from pushsim.sim.config.scenario import Model, Scenario, check_scenario
from pushsim.sim.config.scenario import load_scenario as _load
from pushsim.sim.config.strategy import STRATEGIES, Strategy
from pushsim.sim.outputs.folder import RunFolder
from pushsim.sim.plants.plant import MODELS, RunResult, Trace, simulate

PLANNER_MODES = ("lockstep", "realtime", "inprocess")
ScenarioLike: TypeAlias = Scenario | str | os.PathLike


class SpawnGuardError(RuntimeError):
    """:func:`run` was called while a ``spawn`` child re-imported the calling script."""


GUARD_MESSAGE = (
    "pushsim.run was called while a planner process was starting: the planner runs in its "
    "own process, started with `spawn`, which re-imports the script that called "
    "pushsim.run. Put the call under `if __name__ == \"__main__\":` (or pass "
    "planner=\"inprocess\")."
)


def load_scenario(source: str | os.PathLike) -> Scenario:
    """A scenario from a TOML file or a built-in name (``"paper_fig7"``).

    Raises:
        ScenarioError: Unknown name, unreadable file or invalid content.
    """
    return _load(source)


def builtin_scenarios() -> dict[str, Scenario]:
    """The built-in scenarios by name, in name order (``pushsim scenarios`` lists them)."""
    return {name: _load(path) for name, path in _builtin_paths().items()}


class Result(Mapping):
    """A finished run: reads like its summary (``result["fell"]``), with more attached.

    Attributes:
        scenario: The scenario as run.
        model: "mujoco" or "lip".
        strategy: "full", "zmp" or "stabilizer".
        summary: summary.json's content (dict).
        trace: Per-tick arrays and plans (:class:`pushsim.sim.plants.plant.Trace`).
        wholebody: The robot's own records (:class:`pushsim.sim.plants.wholebody.WholeBodyTrace`),
            None on the two-LIP model.
        out: The run's folder, or None if nothing was written.
        files: What was written, by kind ("summary", "figures", "trace", "rrd", "video").
    """

    def __init__(self, scenario: Scenario, model: Model, strategy: Strategy, run: RunResult,
                 summary: dict, out: Path | None, files: dict[str, Any]):
        self.scenario, self.model, self.strategy = scenario, model, strategy
        self.run_result, self.summary = run, summary
        self.trace: Trace = run.trace
        self.wholebody = run.wholebody
        self.out, self.files = out, files

    def __getitem__(self, key: str) -> Any:
        return self.summary[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.summary)

    def __len__(self) -> int:
        return len(self.summary)

    @property
    def fell(self) -> bool:
        """Whether the robot fell."""
        return bool(self.summary["fell"])

    @property
    def held(self) -> bool:
        """Whether every ``[expect]`` entry held (what exit code 0 means)."""
        return bool(self.summary["expectations"]["held"])

    @property
    def checked(self) -> bool:
        """Whether the ``[expect]`` table was checked (not for an ablation's strategy)."""
        return bool(self.summary["expectations"].get("checked", True))

    def __repr__(self) -> str:
        s = self.summary
        verdict = f"fell at {s['fall_time']:.2f} s" if s["fell"] else "no fall"
        responses = ", ".join(str(p.get("response")) for p in s["pushes"]) or "no pushes"
        expect = ("not checked" if not self.checked else "held" if self.held else "failed")
        return (f"<pushsim.Result {s['scenario']} ({s['model']}, {s['strategy']}): {verdict}, "
                f"{s['steps_taken']} steps, pushes: {responses}; expectations "
                f"{expect}; out={self.out}>")


def _as_scenario(scenario: ScenarioLike) -> Scenario:
    if isinstance(scenario, Scenario):
        return check_scenario(scenario, f"{scenario.name} (Scenario)")
    if isinstance(scenario, str | os.PathLike):
        return _load(scenario)
    raise TypeError(f"scenario: a Scenario, a path or a built-in name (got "
                    f"{type(scenario).__name__})")


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{name}: one of {', '.join(allowed)} (got {value!r})")


def run(scenario: ScenarioLike, model: Model | None = None, strategy: Strategy = "full",
        log: bool = True, out: str | os.PathLike | None = None, *, video: bool = False,
        planner: str = "lockstep", progress: Callable[[float], None] | None = None
        ) -> Result:
    """Run a scenario and write its folder, as ``pushsim run`` does.

    Args:
        scenario: A :class:`Scenario`, a TOML path or a built-in name.
        model: "mujoco" (the whole-body robot) or "lip" (the paper's two-LIP error
            model); None: the scenario's own ``model`` (mujoco unless it says lip).
        strategy: "full" (the paper), "zmp" or "stabilizer" (ablations), "timing" or
            "timing+crossover" (beyond the paper); but for "full" the scenario's
            ``[expect]`` is not checked.
        log: Write ``run.rrd`` (whole-body runs).
        out: The run's folder (default ``runs/<scenario name>`` under the working
            directory).
        video: Also write ``run.mp4`` (whole-body runs; :mod:`pushsim.sim.outputs.video`),
            after everything else is written.
        planner: Planner process mode, "lockstep" (deterministic), "realtime" or
            "inprocess" (:mod:`pushsim.sim.planning.planner_process`).
        progress: Called with the simulated time [s] as the run goes.

    Returns:
        The :class:`Result`.

    Raises:
        ScenarioError: An invalid scenario, with one message per problem.
        pushsim.sim.outputs.folder.FolderBusyError: Another run is writing ``out``.
        ValueError: An unknown model, strategy or planner mode.
        SpawnGuardError: Called unguarded from a script being re-imported by ``spawn``.
        pushsim.sim.outputs.video.VideoUnavailable: ``video`` with no GL backend
            here; everything else was written first.
    """
    sc = _as_scenario(scenario)
    model = model or sc.model
    _choice("model", model, MODELS)
    _choice("strategy", strategy, STRATEGIES)
    _choice("planner", planner, PLANNER_MODES)
    if video and model != "mujoco":
        raise ValueError("video: only the whole-body robot (model 'mujoco') is drawn")
    if model == "mujoco" and planner != "inprocess" and \
            getattr(multiprocessing.current_process(), "_inheriting", False):
        raise SpawnGuardError(GUARD_MESSAGE)
    wall0 = time.perf_counter()
    folder = Path(out) if out is not None else Path("runs") / sc.name
    owned = RunFolder(folder)  # locked and marked incomplete until every output is written
    owned.open()
    try:
        # the records go to unnamed files in the run's folder (pushsim.sim.plants.spool): a
        # long run's memory stays as a short one's
        options: dict[str, Any] = {"spool": folder}
        if model == "mujoco":
            options["planner_mode"] = planner
        result = simulate(sc, model, strategy, progress=progress, **options)
        from pushsim.sim.outputs.write import as_run, write_run

        sc = as_run(sc, result)  # robot-clock pushes at the starts the run gave them
        summary, files = write_run(folder, sc, model, strategy, result, wall0, log=log)
        owned.finish()  # the run is whole; a video is an addition to it
    finally:
        owned.release()  # interrupted or failed: the marker stays, the folder is incomplete
    if video:
        from pushsim.sim.outputs.video import add_to_rrd, render_run

        files["video"] = render_run(folder, progress=True)
        if files.get("rrd") is not None:
            add_to_rrd(files["rrd"], files["video"], folder)
    return Result(sc, model, strategy, result, summary, folder, files)
