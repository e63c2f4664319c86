"""Push-recovery maps: the largest survived push over direction x gait phase, against the LIP bound.

A cell is a direction (``angle`` degrees counter-clockwise from the robot's heading,
0 forward, 90 left) and a phase of one step in the middle of the run (:func:`push_step`,
a step that swings the scenario's ``first_swing`` foot): ``ds`` the middle of double
support, ``ss_start``, ``ss_mid`` and ``ss_late`` (0, 1/2 and 3/4 into single support).
Its value is the largest 50 ms half-sine push on the torso (or ``body``) that the model survives,
by bisection to ``tol`` (survival taken as monotone in the impulse), each probe from
the phase's snapshot (:mod:`pushsim.sim.experiments.probe`). Beside it, the cell's
closed-form LIP bounds (:func:`pushsim.planner.limits.gait_bounds`) for the state the
snapshot is in, as the impulse of the same 50 ms push: ``no_step`` (the footholds as
planned), ``one_step`` (the next landing changed within the planner's region) and
``steps`` (every landing so).

The two-LIP model is a point mass pushed at its CoM, the paper's model; given a
``body``, it is pushed at that body's height instead (:mod:`pushsim.sim.plants.lip`: the CoM
takes ``(h + arm) / h`` of the push, 1.33 on the torso), what the robot pushed there
has to cancel, and its cells' bounds are for that height. The robot's bounds are for a
push at the CoM.

Work is split into tasks of one phase and some directions, so that a phase's
snapshot is made once per task; a task reports each cell as it finishes. A cell's
result depends only on its own inputs (its bisection starts from its own bound,
:data:`GUESS`), so the grouping into tasks, the number of workers and the order
of the cells do not change it. Finished
cells are cached in ``OUT/cells/`` under a key of what decides them (the digest of
the code that does, :func:`code_version`; scenario, model, strategy, phase, angle,
tolerance), so an interrupted map computes only what is missing when run again. A
task whose worker dies is retried once; its cells then fail with the reason, and the
map says which.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, NamedTuple

from pushsim.sim.config.scenario import Model, Profile, Push, PushPhase, Scenario
from pushsim.sim.config.strategy import Strategy
from pushsim.sim.experiments.capability import bisect
from pushsim.sim.experiments.probe import PUSH_BODY, PUSH_DURATION, heading_direction, snapshot

PHASES = ("ds", "ss_start", "ss_mid", "ss_late")
# each phase of a map as a push's `at` and `in` (Gait.time_in: the same moment a scenario's
# `step`/`at` push names)
PHASE_AT: dict[str, tuple[float, PushPhase]] = {
    "ds": (0.5, "double_support"), "ss_start": (0.0, "single_support"),
    "ss_mid": (0.5, "single_support"), "ss_late": (0.75, "single_support")}
FIRST_HI = 60.0  # [N·s] first bracket top where no bound is known
# A cell's first probe, as a share of its own LIP bound: the LIP model reaches about 95 %,
# the robot 43-70 %. It depends on the cell alone, never on a neighbour's result, so that
# a cell is the same whichever task computes it, in whichever order, on any number of
# workers, and whether its map ran whole or was interrupted and resumed.
GUESS = {"lip": 0.93, "mujoco": 0.6}


class Cell(NamedTuple):
    """One map cell."""

    phase: str
    angle: float  # [deg] from the heading, counter-clockwise


def phase_time(scenario: Scenario, step: int, phase: str) -> float:
    """The push time [s] of ``phase`` in step ``step``."""
    at, part = PHASE_AT[phase]
    return scenario.gait.time_in(step, at, part)


def push_step(scenario: Scenario) -> int:
    """The step the map pushes in: the middle of the run, swinging ``first_swing``.

    Raises:
        ValueError: The scenario has too few steps (at least 6 are needed: the gait
            settles, then two steps after the push).
    """
    g = scenario.gait
    n = g.steps if g.steps is not None else int((scenario.duration - g.start) // g.step_time)
    if n < 6:
        raise ValueError(f"{scenario.name}: a map needs a walking gait of at least 6 steps "
                         f"(this one has {n})")
    k = n // 2
    return k - (k % 2)


def probe_scenario(scenario: Scenario) -> Scenario:
    """The scenario without pushes or expectations, long enough for any probe."""
    from pushsim.sim.experiments.probe import AFTER

    k = push_step(scenario)
    end = phase_time(scenario, k, "ss_late") + PUSH_DURATION + AFTER + 0.1
    return scenario.replace(push=[], expect={}, duration=max(scenario.duration, end))


def swing_side_name(scenario: Scenario, angle: float) -> str:
    """The direction's name relative to the step's feet (the step swings first_swing)."""
    lateral = math.sin(math.radians(angle))
    along = math.cos(math.radians(angle))
    if abs(lateral) < 1e-9:
        return "forward" if along > 0 else "backward"
    left = lateral > 0
    swing_left = scenario.gait.first_swing == "left"
    side = "toward the swing side" if left == swing_left else "toward the stance side"
    return f"{side} ({'left' if left else 'right'})"


# What a cell's result depends on: the planner, the stabilizer, the model, the plants and
# the controller, and the map's probes and bisection; not the CLI, the API or the outputs.
DECIDING = ("planner/*.py", "stabilizer/*.py", "models/e2dr/*.xml", "sim/config/*.py",
            "sim/robot/*.py", "sim/plants/*.py", "sim/planning/*.py",
            "sim/experiments/probe.py", "sim/experiments/pushmap.py",
            "sim/experiments/capability.py")


def code_version() -> str:
    """A digest of the code and model that decide a cell (``DECIDING``)."""
    from pushsim.sim.config.resources import PACKAGE_ROOT

    h = hashlib.sha256()
    files = {p for pattern in DECIDING for p in PACKAGE_ROOT.glob(pattern)}
    for p in sorted(files):
        h.update(p.relative_to(PACKAGE_ROOT).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def cell_key(version: str, scenario: Scenario, model: Model, strategy: Strategy, cell: Cell,
             tol: float, regimes: bool = False, body: str = PUSH_BODY) -> str:
    """The cache key of a cell: what decides its result.

    The code's digest (``version``), the scenario, the model, the strategy, the cell and
    the bisection; for the robot also its controller constants in force (the defaults
    with the scenario's ``[controller]`` entries).
    """
    from pushsim.sim.config.controller import as_dict
    from pushsim.sim.config.strategy import params_for

    constants = as_dict(params_for(scenario.controller, strategy)) \
        if model == "mujoco" else None
    text = json.dumps([version, scenario.model_dump(mode="json"), model, strategy,
                       cell.phase, round(cell.angle, 9), tol] + (["regimes"] if regimes else [])
                      + ([body] if body != PUSH_BODY else []) + [constants], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def thresholds(respond: Callable[[float], str], survived: float, tol: float
               ) -> tuple[dict, list]:
    """The none -> zmp and zmp -> footstep thresholds [N·s] below ``survived``, bisected.

    Each is a bracket [largest below, smallest at or above], or None when the level is
    not reached by the largest survived push.
    """
    rank = {"none": 0, "zmp": 1, "footstep": 2}
    probes: list = []
    seen: dict[float, int] = {}

    def level(j: float) -> int:
        if j not in seen:
            r = respond(j)
            probes.append([j, r])
            seen[j] = rank[r]
        return seen[j]

    out: dict = {}
    lo = 0.0
    for name, want in (("none_to_zmp", 1), ("zmp_to_footstep", 2)):
        if survived <= 0.0 or level(survived) < want:
            out[name] = None
            continue
        a, b = lo, survived
        while b - a > tol:
            mid = 0.5 * (a + b)
            a, b = (a, mid) if level(mid) >= want else (mid, b)
        out[name] = [a, b]
        lo = a
    return out, probes


def run_task(scenario: Scenario, model: Model, strategy: Strategy, phase: str,
             angles: list[float], tol: float, report: Callable[[dict], None] | None = None,
             regimes: bool = False, body: str | None = PUSH_BODY,
             lip_like: tuple[str, ...] = (), profile: Profile = "half_sine") -> list[dict]:
    """One task: the phase's snapshot, then each direction's bisection (cell dicts).

    With ``regimes``, also the response thresholds below the capability (:func:`thresholds`).
    ``body``: the robot body the pushes act on (None: the torso); on the two-LIP model the
    body whose height it is pushed at (None: at the point mass; module docstring).
    ``lip_like``: the robot's planner settings the two-LIP model takes (:data:`LIP_LIKE`).
    ``profile``: the pushes' profile, "half_sine" or "constant" (:class:`Push`), over
    :data:`PUSH_DURATION` either way.
    """
    from pushsim.planner.limits import gait_bounds, push_factor
    from pushsim.sim.config.gait import step_limits
    from pushsim.sim.config.strategy import apply
    from pushsim.sim.plants.lip import LipParams
    from pushsim.sim.robot.model import MASS

    sc = probe_scenario(scenario)
    step = push_step(scenario)
    t_push = phase_time(scenario, step, phase)
    wall0 = time.perf_counter()
    lip_at_body = model == "lip" and body is not None
    pushed = body or PUSH_BODY
    snap = snapshot(model, sc, strategy, t_push, lip_at_body, lip_like if model == "lip" else ())
    snap_s = time.perf_counter() - wall0
    xi0, feet, heading = snap.state()
    region = step_limits(apply(sc, strategy)[0])  # the strategy's step region
    lip = LipParams(at_body=lip_at_body)  # the bounds are the two-LIP model's
    omega = lip.omega
    factor = push_factor(PUSH_DURATION, omega, profile) * lip.push_gain(pushed)
    out: list[dict[str, Any]] = []
    try:
        for angle in angles:
            cell0 = time.perf_counter()
            direction = heading_direction(heading, angle)
            kick = gait_bounds(MASS, omega, snap.timing, t_push, feet, xi0, direction[:2],
                               **region)
            bound = {k: round(v / factor, 3) for k, v in kick._asdict().items()}
            known = bound["steps"] > 1.0
            hi = 2.0 * bound["steps"] if known else FIRST_HI

            def survives(j: float, direction=direction) -> bool:
                return snap.probe(Push(t=t_push, impulse=j, duration=PUSH_DURATION,
                                       profile=profile, direction=direction, body=pushed))

            lo, up, probes = bisect(survives, hi=hi, tol=tol,
                                    guess=GUESS[model] * bound["steps"] if known else None)
            cell = {"phase": phase, "angle": angle, "name": swing_side_name(scenario, angle),
                    # exact values, so that a cell's probes can be run again as they were:
                    # near the robot's limit survival flips with 1e-5 N*s (the lab notebook)
                    "step": step, "t": t_push, "direction": list(direction),
                    "survived": lo, "failed": up,
                    "survived_delta_v": round(lo / MASS, 4),
                    "probes": [[j, ok] for j, ok in probes], "lip_bound": bound,
                    "robot_over_bound": round(lo / bound["steps"], 4) if bound["steps"] > 0
                    else None,
                    "wall_time": round(time.perf_counter() - cell0 +
                                       (snap_s if not out else 0.0), 3),
                    "status": "done"}
            if regimes:
                def respond(j: float, direction=direction) -> str:
                    return snap.respond(Push(t=t_push, impulse=j, duration=PUSH_DURATION,
                                             profile=profile, direction=direction,
                                             body=pushed))

                cell["thresholds"], cell["threshold_probes"] = thresholds(respond, lo, tol)
                cell["wall_time"] = round(time.perf_counter() - cell0 +
                                          (snap_s if not out else 0.0), 3)
            out.append(cell)
            if report is not None:
                report(cell)
    finally:
        snap.close()
    return out


def tasks_for(cells: Iterable[Cell], jobs: int, phases: tuple[str, ...]
              ) -> list[tuple[str, list[float]]]:
    """Cells grouped into tasks: per phase, as few chunks as keep ``jobs`` workers busy."""
    by_phase: dict[str, list[float]] = {}
    for c in cells:
        by_phase.setdefault(c.phase, []).append(c.angle)
    chunks = max(1, math.ceil(jobs / max(1, len(by_phase))))
    tasks = []
    for phase in phases:
        angles = by_phase.get(phase, [])
        if not angles:
            continue
        n = min(chunks, len(angles))
        size = math.ceil(len(angles) / n)
        tasks += [(phase, angles[i:i + size]) for i in range(0, len(angles), size)]
    return tasks


class MapResult(NamedTuple):
    """A finished map."""

    meta: dict
    cells: list[dict]  # in (phase, angle) order

    def cell(self, phase: str, angle: float) -> dict | None:
        """The cell at (phase, angle), if there is one."""
        return next((c for c in self.cells if c["phase"] == phase and
                     abs(c["angle"] - angle) < 1e-9), None)


def angles_of(n: int) -> list[float]:
    """``n`` directions evenly spaced from forward [deg]."""
    return [round(360.0 * i / n, 6) for i in range(n)]


def make_map(scenario: Scenario, model: Model = "lip", strategy: Strategy = "full",
             directions: int = 8, phases: tuple[str, ...] = PHASES, tol: float = 1.0,
             jobs: int | None = None, backend: str = "local", address: str | None = None,
             out: Path | None = None, progress: Callable[[int, int], None] | None = None,
             regimes: bool = False, body: str | None = None,
             lip_like: tuple[str, ...] = (), profile: Profile = "half_sine") -> MapResult:
    """Every cell of the map, from the cache where it has them (module docstring).

    ``body``: the body pushed (None: the torso); on the two-LIP model the body whose
    height it is pushed at (None: at its point mass). ``lip_like``: the robot's planner
    settings the two-LIP model takes (:data:`pushsim.sim.experiments.probe.LIP_LIKE`):
    "margins", its soles' margins; "delay", its pipelined plans' delay; "legs", its
    legs' angular momentum (:class:`pushsim.sim.plants.lip.LegMomentum`). ``profile``:
    the pushes' profile, "half_sine" (the paper's, and the default) or "constant".
    """
    from pushsim.sim.experiments.backends import run_tasks

    wall0 = time.perf_counter()
    jobs = jobs or os.cpu_count() or 1
    version = code_version()
    cells = [Cell(p, a) for p in phases for a in angles_of(directions)]
    cache = None if out is None else out / "cells"
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
    done: dict[Cell, dict] = {}
    if model == "mujoco":
        body = body or PUSH_BODY
        key_body = body
    else:
        key_body = PUSH_BODY if body is None else f"lip at {body}"
        for setting in sorted(set(lip_like)):
            key_body += f", the robot's {setting}"
    if profile != "half_sine":  # (the half sine's keys as they were)
        key_body += f", {profile}"
    keys = {c: cell_key(version, scenario, model, strategy, c, tol, regimes, key_body)
            for c in cells}
    for c in cells:
        path = None if cache is None else cache / f"{keys[c]}.json"
        if path is not None and path.is_file():
            done[c] = json.loads(path.read_text())
    cached = len(done)

    def record(cell: dict) -> None:
        c = Cell(cell["phase"], cell["angle"])
        done[c] = cell
        if cache is not None and cell.get("status") == "done":
            tmp = cache / f"{keys[c]}.tmp"
            tmp.write_text(json.dumps(cell, indent=1) + "\n")
            tmp.replace(cache / f"{keys[c]}.json")  # whole or not at all
        if progress is not None:
            progress(len(done), len(cells))

    if progress is not None:
        progress(len(done), len(cells))
    missing = [c for c in cells if c not in done]
    tasks = tasks_for(missing, jobs, phases)
    failures = run_tasks(tasks, scenario, model, strategy, tol, jobs, backend, address,
                         record, regimes, body, lip_like if model == "lip" else (), profile)
    for (phase, angles), reason in failures:
        for a in angles:
            if Cell(phase, a) not in done:
                record({"phase": phase, "angle": a, "name": swing_side_name(scenario, a),
                        "status": "failed", "reason": reason})
    ordered = [done[c] for c in cells]
    meta = {"scenario": scenario.name, "model": model, "strategy": strategy,
            "directions": directions, "phases": list(phases), "tol": tol, "regimes": regimes,
            "push": push_meta(model, body, profile),
            "lip_like": sorted(set(lip_like)) if model == "lip" else [],
            "step": push_step(scenario), "code_version": version, "backend": backend,
            "jobs": jobs, "cells_from_cache": cached,
            "failed_cells": [[c["phase"], c["angle"]] for c in ordered
                             if c.get("status") != "done"],
            "wall_time": round(time.perf_counter() - wall0, 2)}
    return MapResult(meta, ordered)


def push_meta(model: Model, body: str | None, profile: Profile = "half_sine") -> dict:
    """The map's push: profile, duration and where it acts."""
    meta: dict[str, Any] = {"profile": "half sine" if profile == "half_sine" else profile,
                            "duration": PUSH_DURATION, "body": body}
    if model == "lip":
        from pushsim.sim.plants.lip import LipParams

        meta["at"] = "point mass" if body is None else "body height"
        if body is not None:
            from pushsim.sim.robot.model import body_arm

            meta["arm"] = round(body_arm(body), 4)
            meta["gain"] = round(LipParams(at_body=True).push_gain(body), 4)
    return meta


def ratios(result: MapResult, lip: MapResult) -> dict:
    """Robot / LIP per cell (``"phase angle"``: ratio) and their summary."""
    per: dict[str, float] = {}
    for c in result.cells:
        o = lip.cell(c["phase"], c["angle"])
        if c.get("status") == "done" and o and o.get("status") == "done" and o["survived"] > 0:
            per[f"{c['phase']} {c['angle']:g}"] = c["survived"] / o["survived"]
    v = list(per.values())  # counted unrounded: 0.89996 is not 90 %

    def r4(x: float | None) -> float | None:
        return None if x is None else round(x, 4)

    return {"cells": {k: round(x, 4) for k, x in per.items()},
            "mean": r4(sum(v) / len(v)) if v else None, "min": r4(min(v, default=None)),
            "max": r4(max(v, default=None)), "at_least_80": sum(r >= 0.8 for r in v),
            "at_least_90": sum(r >= 0.9 for r in v), "n": len(v)}


def write_map(result: MapResult, out: Path, lip: MapResult | None = None,
              lip_at: MapResult | None = None) -> list[Path]:
    """map.json, map.csv and the figures into ``out``; returns the paths.

    ``lip``: the two-LIP model's map pushed at its point mass; ``lip_at``: pushed at
    the robot's pushed body's height. With either, ``robot_over_lip`` in map.json holds
    the ratio per cell and ``map_lip_ratio.png`` draws it.
    """
    out.mkdir(parents=True, exist_ok=True)
    doc: dict[str, Any] = {**result.meta, "cells": result.cells}
    keep = ("phase", "angle", "survived", "failed", "status")
    for key, other in (("lip_map", lip), ("lip_map_at_body", lip_at)):
        if other is not None:
            doc[key] = {"meta": other.meta,
                        "cells": [{k: c.get(k) for k in keep} for c in other.cells]}
    if lip is not None or lip_at is not None:
        doc["robot_over_lip"] = {name: ratios(result, other) for name, other in
                                 (("point_mass", lip), ("at_body", lip_at)) if other is not None}
    paths = [out / "map.json", out / "map.csv"]
    paths[0].write_text(json.dumps(doc, indent=1) + "\n")
    rows = ["phase,angle_deg,name,survived_Ns,failed_Ns,delta_v_mps,lip_no_step_Ns,"
            "lip_one_step_Ns,lip_steps_Ns,robot_over_bound,lip_map_Ns,lip_map_at_body_Ns,"
            "wall_time_s,status"]

    def survived(m: MapResult | None, c: dict) -> Any:
        o = None if m is None else m.cell(c["phase"], c["angle"])
        return "" if o is None else o.get("survived", "")

    for c in result.cells:
        b = c.get("lip_bound") or {}
        rows.append(",".join(str(v) for v in (
            c["phase"], c["angle"], f'"{c["name"]}"', c.get("survived", ""),
            c.get("failed", ""), c.get("survived_delta_v", ""), b.get("no_step", ""),
            b.get("one_step", ""), b.get("steps", ""), c.get("robot_over_bound", ""),
            survived(lip, c), survived(lip_at, c), c.get("wall_time", ""),
            c.get("status", ""))))
    paths[1].write_text("\n".join(rows) + "\n")
    from pushsim.sim.experiments.mapfigures import heatmap, lip_ratio, polar

    paths += polar(result, out, lip, lip_at)
    paths.append(heatmap(result, out / "map_ratio.png"))
    if lip is not None or lip_at is not None:
        paths.append(lip_ratio(result, out / "map_lip_ratio.png", lip, lip_at))
    return paths
