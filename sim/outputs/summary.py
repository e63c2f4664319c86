"""summary.json (a contract: the architecture page): verdicts, responses, timing, expectations.

Response of a push, from the plan's own outputs in the window from the push
until two steps later: "footstep" if any planned footstep moved by
more than :data:`THRESHOLDS` ``.footstep`` from the unperturbed plan made at the
same time; else "zmp" if the ZMP reference moved more than ``.zmp`` from the
unperturbed one; else "none". "Unperturbed" is a shadow run forked at the push's
start: what the plan would have been had the push not come (the two-LIP model:
the controller driven with no virtual ZMP, pushsim.sim.robot.walker.shadow; the whole-body
robot: the whole run copied, planner process included, pushsim.sim.plants.wholebody).

Moves are measured along the push's horizontal direction, as the paper reads its
sagittal pushes in the sagittal plane (its Fig. 7 (c)-(e)): the response to a push
is what the plan does against it. Moves across the push are reported
(``across_push``) but do not classify. They matter when the robot's own lateral
control saturates: before the foot force difference control (pushsim.stabilizer), a
4-9 N*s forward push shifted the lateral plan 2-3.5 mm a step later; with it,
0.05 mm.
"""

from __future__ import annotations

import json
import math
import platform
from pathlib import Path
from typing import NamedTuple

import numpy as np

from pushsim.sim.config.scenario import Model, Scenario
from pushsim.sim.config.strategy import Strategy
from pushsim.sim.outputs.fall import analyse


class Thresholds(NamedTuple):
    """What counts as a response [m]."""

    footstep: float = 0.005
    zmp: float = 0.002


THRESHOLDS = Thresholds()


def _stats(values) -> dict:
    v = np.asarray(values, float)
    if v.size == 0:
        return {"median": None, "p99": None, "max": None}
    return {"median": round(float(np.median(v)), 4), "p99": round(float(np.percentile(v, 99)), 4),
            "max": round(float(v.max()), 4)}


LATE_TOLERANCE_MS = 2.0  # a realtime tick is late when it starts a whole control period
# (2 ms) after its due time on the wall clock: it has missed its slot


def late_ticks(wb) -> dict | None:
    """Realtime mode: the control ticks that started late, their share, the worst lateness.

    Late: ``LATE_TOLERANCE_MS`` after the tick's due time on the wall clock. None in the
    other modes (nothing is paced).
    """
    behind = np.asarray(wb.behind_ms, float)
    if wb.planner_mode != "realtime" or behind.size == 0:
        return None
    late = behind > LATE_TOLERANCE_MS
    paced = wb.paced
    return {"ticks": int(behind.size), "late_ticks": int(late.sum()),
            "late_share": round(float(late.mean()), 6), "worst_ms": round(float(behind.max()), 3),
            "tolerance_ms": LATE_TOLERANCE_MS,
            # the paced loop's own real-time factor (realtime_factor counts the set-up, the
            # planner process's start and the outputs too)
            "loop_realtime_factor": round(paced[0] / paced[1], 4) if paced and paced[1] > 0
            else None}


def _along(direction) -> np.ndarray | None:
    """Horizontal unit vector of a push direction (None for a vertical push)."""
    u = np.asarray(direction[:2], float)
    n = float(np.linalg.norm(u))
    return u / n if n > 1e-6 else None


def push_response(trace, index: int, push, step_time: float) -> dict:
    """Classify push ``index`` (module docstring) against its unperturbed shadow run."""
    t0, t1 = push.start, push.start + 2.0 * step_time
    u = _along(push.direction)

    def split(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """|along|, |across| of rows of 2-vectors (vertical push: the norm, 0)."""
        d = np.atleast_2d(d)
        if u is None:
            return np.linalg.norm(d, axis=1), np.zeros(len(d))
        return np.abs(d @ u), np.abs(d @ np.array([-u[1], u[0]]))

    moved = moved_across = zmp_shift = zmp_across = 0.0
    change = np.zeros(2)
    shadow = trace.shadows.get(index)
    if shadow is not None:
        s_t, s_ref, s_plans = shadow
        by_time = {round(t, 6): p for t, p in s_plans}
        s_times = np.array([t for t, _p in s_plans])
        for t, p in trace.plans:
            if not t0 - 1e-9 <= t <= t1:
                continue
            ref = by_time.get(round(t, 6))
            if ref is None:  # applied when the shadow applied none (realtime: as plans
                # arrive): against the shadow's plan in force then
                k = int(np.searchsorted(s_times, t + 1e-9)) - 1
                if k < 0:
                    continue
                ref = s_plans[k][1]
            ref_steps = {f.step: f.foot for f in ref.footsteps}
            for f in p.footsteps:
                if f.step in ref_steps:
                    d = np.array([f.foot.x - ref_steps[f.step].x, f.foot.y - ref_steps[f.step].y])
                    along, across = (float(v[0]) for v in split(d))
                    moved_across = max(moved_across, across)
                    if along > moved:
                        moved, change = along, d
        k = np.searchsorted(trace.t, s_t[0] - 1e-9)
        n = min(len(s_t), len(trace.t) - k)
        if n > 0:
            z_along, z_across = split(trace.p_ref[k:k + n] - s_ref[:n])
            zmp_shift, zmp_across = float(z_along.max()), float(z_across.max())
    win = (trace.t >= t0) & (trace.t <= t1)
    virt, virt_across = (float(v.max()) for v in split(trace.virt[win])) if np.any(win) \
        else (0.0, 0.0)
    if moved > THRESHOLDS.footstep:
        response = "footstep"
    elif zmp_shift > THRESHOLDS.zmp:
        response = "zmp"
    else:
        response = "none"
    return {"response": response, "max_virtual_zmp": round(virt, 5),
            "max_zmp_reference_shift": round(zmp_shift, 5),
            "footstep_change": [round(float(c), 5) for c in change],
            "across_push": {"max_virtual_zmp": round(virt_across, 5),
                            "max_zmp_reference_shift": round(zmp_across, 5),
                            "max_footstep_change": round(moved_across, 5)}}


def build_summary(scenario: Scenario, model: Model, result, wall_time: float,
                  strategy: Strategy = "full", fall_analysis: dict | None = None) -> dict:
    """The summary dict of a finished run (a :class:`pushsim.sim.plants.plant.RunResult`).

    ``wall_time`` [s]: what the run cost, logging included; ``strategy``: the run's
    (:mod:`pushsim.sim.config.strategy`; an ablation's ``[expect]`` is not checked);
    ``fall_analysis``: :func:`pushsim.sim.outputs.fall.analyse` of the run, if the caller
    has it already.
    """
    tr = result.trace
    sim_time = float(tr.t[-1]) + (tr.t[1] - tr.t[0] if len(tr.t) > 1 else 0.0)
    replans = tr.replans
    status = list(replans.column("status"))
    capped = replans.column("capped")
    pushes = []
    for i, p in enumerate(scenario.push):
        entry = {"t": p.start, "impulse": round(p.magnitude, 4), "direction": list(p.direction),
                 "delta_v": round(p.magnitude / result.mass, 4)}
        if p.profile != "half_sine":
            entry["profile"] = p.profile
        if p.step is not None:  # given in gait terms: as given, beside the t it resolved to
            entry.update(step=p.step, at=p.at, **({"in": p.phase} if p.phase else {}))
        if p.clock != "gait":  # t: where the robot's own phase started it
            entry["clock"] = p.clock
        if result.fell and result.fall_time is not None and result.fall_time < p.start:
            entry.update(response=None, survived=False, note="fell before this push")
        else:
            entry.update(push_response(tr, i, p, scenario.gait.step_time))
            later = [q.start for q in scenario.push if q.start > p.start]
            entry["survived"] = bool(not result.fell or (
                result.fall_time is not None and later and result.fall_time >= later[0]))
        pushes.append(entry)
    summary = {
        "scenario": scenario.name, "model": model, "fell": bool(result.fell),
        "fall_time": result.fall_time, "fall_reason": result.fall_reason,
        "sim_time": round(sim_time, 6), "wall_time": round(wall_time, 3),
        "realtime_factor": round(sim_time / wall_time, 3) if wall_time > 0 else None,
        "steps_taken": result.steps_taken,
        "planner": {
            "solver": result.solver, "replans": len(replans),
            "failures": sum(s in ("relaxed", "failed") for s in status),
            "full_sole": sum(s == "full_sole" for s in status),
            "relaxed": sum(s == "relaxed" for s in status),
            "kept_previous": sum(s == "failed" for s in status),
            # re-plans with a QP solve stopped at its iteration limit, and those solves
            "capped": int(np.count_nonzero(capped)),
            "capped_solves": int(capped.sum()),
            "qp_solve_ms": _stats(replans.column("solve_ms")),
            "cycle_ms": _stats(replans.column("cycle_ms")),
            "iterations": _stats(replans.column("iterations")),
        },
        "pushes": pushes,
        "fall_analysis": fall_analysis if fall_analysis is not None else
        analyse(result, scenario, strategy=strategy),
        "machine": {"cpu": cpu_model(), "python": platform.python_version()},
    }
    from pushsim.sim.config.strategy import apply

    ran = apply(scenario, strategy)[0].planner  # the [planner] the run had (its strategy's)
    if ran.timing:  # step timing on: what it re-timed
        tm = result.timing
        summary["planner"]["timing"] = {
            "retimed_steps": [{"step": r.step, "single_support": round(r.single_support, 4),
                               "next_double_support": round(r.next_double_support, 4)}
                              for r in (tm.retimes if tm is not None else ())],
            "retimed_plans": sum(p.timing is not None for _, p in tr.plans),
            "late": sum(s == "late" for s in status),  # re-timed too late: plan in force kept
        }
    if ran.crossover:  # crossover steps on: which steps crossed
        crossed = [(p.changed_step, p.crossover) for _, p in tr.plans if p.crossover]
        summary["planner"]["crossover"] = {
            "crossed_plans": len(crossed),
            "crossed_steps": sorted({step for step, _ in crossed}),
            "regions": sorted({region for _, region in crossed}),  # -1 behind, +1 in front
        }
    summary["expectations"] = check_expectations(scenario, summary)
    summary["strategy"] = strategy
    if strategy != "full":  # [expect] describes the paper's strategy
        summary["expectations"] = {"held": True, "failed": [], "checked": False,
                                   "note": f"not checked: strategy {strategy!r} (ablation; "
                                           "[expect] describes the paper's strategy)"}
    wb = result.wholebody
    if wb is not None:
        summary["control_tick_ms"] = {**_stats(wb.tick_ms), "late": late_ticks(wb)}
        summary["landing_error_m"] = _stats(wb.landing_error)
        summary["landing_drift_m"] = _stats(wb.landing_drift)
        summary["planner"].update(mode=wb.planner_mode, process_faults=wb.planner_faults,
                                  restarts=wb.planner_restarts, latency_ms=_stats(wb.latency_ms))
        # the robot the controller faced: presets, noise, delay, model error
        from pushsim.sim.robot.realism import realism_of

        summary["robot"] = realism_of(scenario).as_dict()
        if result.controller is not None:  # the constants in force ([controller] included)
            summary["controller"] = result.controller
        trunk = getattr(wb, "trunk", np.zeros((0, 2)))
        if len(trunk):  # the hip strategy (pushsim.stabilizer.hip): how far the trunk turned
            dt = float(tr.t[1] - tr.t[0]) if len(tr.t) > 1 else 0.0
            peak = np.degrees(np.abs(trunk).max(axis=0))
            turned = int(np.count_nonzero(np.any(trunk != 0.0, axis=1)))
            summary["hip"] = {"max_roll_deg": round(float(peak[0]), 3),
                              "max_pitch_deg": round(float(peak[1]), 3),
                              "turned_s": round(dt * turned, 3)}
    return summary


def check_expectations(scenario: Scenario, summary: dict) -> dict:
    """Compare a summary with the scenario's [expect] table."""
    failed = []
    exp = scenario.expect
    if exp.fall is not None and exp.fall != summary["fell"]:
        failed.append(f"fall: expected {str(exp.fall).lower()}, got {str(summary['fell']).lower()}"
                      + (f" at t = {summary['fall_time']:.3f} s" if summary["fell"] else ""))
    if exp.responses is not None:
        for i, (want, got) in enumerate(zip(exp.responses, summary["pushes"], strict=True)):
            if got["response"] != want:
                failed.append(f"responses[{i}] (push at t = {got['t']:g} s, "
                              f"{got['impulse']:g} N*s): expected {want!r}, got "
                              f"{got['response']!r}")
    return {"held": not failed, "failed": failed, "checked": True}


def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo; else platform.processor())."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def write_summary(summary: dict, path: Path) -> None:
    """Write summary.json (non-finite floats become null, numpy scalars plain numbers)."""
    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, list | tuple):
            return [clean(v) for v in x]
        if isinstance(x, np.generic):
            return clean(x.item())
        return x

    path.write_text(json.dumps(clean(summary), indent=2) + "\n")
