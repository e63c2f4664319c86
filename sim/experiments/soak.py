"""``pushsim bench soak``: long whole-body runs, for leaks, slow-downs and drift.

Three runs of the whole-body robot, each as ``pushsim run`` makes it (lockstep planner
process, run.rrd written), each in its own process so that its peak memory is its own:

* ``baseline``: one minute on the spot, the reference for memory;
* ``in_place``: walking on the spot (10 minutes by default);
* ``mixed``: forward at 0.3 m/s, turning at 0.3 rad/s and on the spot, 20 s each in
  turn, with a 10 N·s push on the torso every 10 s, from each of 8 directions in turn
  (5 minutes by default).

Each run reports whether it fell; the peak RSS of its own process (writing the run
folder included) and of its planner process; its RSS sampled every simulated second
while it simulates, the first minute's largest against the last minute's, beside
the size of the run's own records (per-tick arrays, plans and re-plans), which grow
linearly with the simulated time: the arrays go to files in the run's folder as it
runs (:mod:`pushsim.sim.plants.spool`), the plans and re-plans stay in memory in columns
(:mod:`pushsim.sim.planning.runlog`);
the control tick's p99 [ms] over the first and the last minute; and, on the spot, how
far the planned footholds crept (the walker's feet, mid-point of the two, per step).

``--short`` (SHORT, CI): a minute in all, 30 s on the spot and 30 s mixed, a 15 s
baseline, the "minutes" then 15 s.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from pushsim.sim.config.scenario import Command, Gait, Push, Scenario

MIXED_SEGMENT = 20.0  # [s] of each command in the mixed run
PUSH_EVERY, PUSH_IMPULSE = 10.0, 10.0  # [s], [N·s]
COMMANDS = ((0.3, 0.0), (0.0, 0.3), (0.0, 0.0))  # (vx [m/s], yaw rate [rad/s]) in turn
SHORT = (30.0, 30.0, 15.0, 15.0)  # [s] in place, mixed, baseline, "minute" of --short
RSS_EVERY = 1.0  # [s] of simulated time between RSS samples (while it simulates)


def in_place(duration: float, name: str = "soak_in_place") -> Scenario:
    """Walking on the spot for ``duration`` [s], unpushed; the steps end before it."""
    gait = Gait()
    steps = int((duration - gait.start - 0.5) // gait.step_time)
    return Scenario(name=name, duration=duration, gait=Gait(steps=steps))


def mixed(duration: float) -> Scenario:
    """Forward, turning and on the spot in turn, a push every PUSH_EVERY s (docstring)."""
    gait = Gait()
    steps = int((duration - gait.start - 0.5) // gait.step_time)
    n_seg = math.ceil(duration / MIXED_SEGMENT)
    commands = tuple(Command(t=k * MIXED_SEGMENT, vx=COMMANDS[k % 3][0],
                             yaw_rate=COMMANDS[k % 3][1]) for k in range(n_seg))
    pushes = []
    for k in range(1, int((duration - 2.0) // PUSH_EVERY) + 1):
        a = 2.0 * math.pi * (k % 8) / 8.0
        pushes.append(Push(t=k * PUSH_EVERY, impulse=PUSH_IMPULSE,
                           direction=(math.cos(a), math.sin(a), 0.0)))
    return Scenario(name="soak_mixed", duration=duration,
                    gait=Gait(steps=steps, commands=commands), push=tuple(pushes))


def _minutes(values: np.ndarray, dt: float, minute: float) -> tuple[np.ndarray, np.ndarray]:
    n = max(1, int(round(minute / dt)))
    return values[:n], values[-n:]


def child(scenario_json: str, out: str, minute: float) -> None:
    """The soak run itself, in its own process: run, then write ``out/soak.json``."""
    from pushsim.sim.api import run

    samples: list[tuple[float, float]] = []  # (simulated time [s], RSS [B])
    page = os.sysconf("SC_PAGE_SIZE")
    helpers = [0.0]  # the largest peak RSS [MB] of a process this one started (the planner's)

    def sample(t: float) -> None:  # the run's progress callback, during the simulation
        if not samples or t >= samples[-1][0] + RSS_EVERY:
            with open("/proc/self/statm") as f:
                samples.append((t, int(f.read().split()[1]) * page))
            helpers[0] = max(helpers[0], _children_peak_mb())

    sc = Scenario.model_validate_json(scenario_json)
    result = run(sc, out=out, progress=sample)
    own_peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB
    wb, tr = result.wholebody, result.trace
    dt = float(tr.t[1] - tr.t[0])
    first, last = _minutes(np.asarray(wb.tick_ms), dt, minute)
    sim_t = np.array([s[0] for s in samples])
    rss = np.array([s[1] for s in samples], float) / 2**20
    early, late = rss[sim_t <= minute], rss[sim_t >= sim_t[-1] - minute]
    records = _records_mb(tr, wb)
    feet = tr.feet.mean(axis=1)  # (N, 2): mid-point of the planned footholds
    steps = max(int(result.summary["steps_taken"]), 1)
    creep = feet[-1] - feet[0]
    report = {
        "scenario": sc.name, "sim_time_s": sc.duration, "fell": result.fell,
        "fall_time": result.summary["fall_time"], "steps": steps,
        "pushes": len(sc.push), "realtime_factor": result.summary["realtime_factor"],
        "tick_p99_ms": {"first_minute": round(float(np.percentile(first, 99)), 3),
                        "last_minute": round(float(np.percentile(last, 99)), 3)},
        "tick_median_ms": {"first_minute": round(float(np.median(first)), 3),
                           "last_minute": round(float(np.median(last)), 3)},
        "rss_mb": {"first_minute_max": round(float(early.max()), 1),
                   "last_minute_max": round(float(late.max()), 1)},
        # each process's own peak: the run's (writing its folder included) and its
        # planner process's (its QP caches, bounded: pushsim.planner.planner.MATRIX_CACHE)
        "peak_rss_mb": {"run": round(own_peak, 1), "planner": round(helpers[0], 1)},
        # the run's records (arrays on disk, plans in memory) and what of them accrues
        # between the two minutes (they grow linearly in time)
        "records_mb": round(records, 1),
        "records_growth_mb": round(records * (float(sim_t[-1]) - minute) / sc.duration, 1),
        "foothold_creep_mm": {"x": round(1e3 * float(creep[0]), 2),
                              "y": round(1e3 * float(creep[1]), 2),
                              "per_step_x": round(1e3 * float(creep[0]) / steps, 4)},
    }
    (Path(out) / "soak.json").write_text(json.dumps(report, indent=2) + "\n")


def _children_peak_mb() -> float:
    """The largest peak RSS (VmHWM) [MB] among this process's child processes, 0 if none."""
    peak = 0.0
    for task in Path("/proc/self/task").iterdir():
        try:
            pids = (task / "children").read_text().split()
        except OSError:
            continue
        for pid in pids:
            try:
                status = Path(f"/proc/{pid}/status").read_text()
            except OSError:  # gone meanwhile
                continue
            for line in status.splitlines():
                if line.startswith("VmHWM:"):
                    peak = max(peak, int(line.split()[1]) / 1024)
    return peak


def _records_mb(trace, wholebody) -> float:
    """The run's records [MB]: per-tick arrays, plans and re-plans.

    The arrays exactly; the plans and re-plans by their pickled size, a lower bound of
    what they hold in memory.
    """
    arrays = [v for v in (*trace, *wholebody) if isinstance(v, np.ndarray)]
    arrays += [a for v in wholebody if isinstance(v, tuple) for a in v
               if isinstance(a, np.ndarray)]
    size = sum(a.nbytes for a in arrays)
    size += len(pickle.dumps((trace.plans, trace.replans)))
    return size / 2**20


def _run_one(sc: Scenario, out: Path, minute: float) -> dict:
    """:func:`child` in a fresh Python; its report with the process's peak RSS."""
    out.mkdir(parents=True, exist_ok=True)
    code = ("import sys; from pushsim.sim.experiments.soak import child; "
            "child(sys.stdin.read(), sys.argv[1], float(sys.argv[2]))")
    proc = subprocess.Popen([sys.executable, "-c", code, str(out), str(minute)],
                            stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    assert proc.stdin is not None
    proc.stdin.write(sc.model_dump_json())
    proc.stdin.close()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"soak run {sc.name} exited with code {proc.returncode}")
    report = json.loads((out / "soak.json").read_text())
    # the largest of the run and the processes it waited for (its planner's), as measured
    # by the system: at least each of the two the run measured itself
    report["peak_rss_mb"]["any"] = round(usage.ru_maxrss / 1024, 1)  # Linux: KiB
    return report


def soak(in_place_s: float = 600.0, mixed_s: float = 300.0, baseline_s: float = 60.0,
         minute: float = 60.0, out: Path | None = None, progress=None) -> dict:
    """The three runs (module docstring); their reports and the comparisons."""
    runs = (("baseline", in_place(baseline_s, "soak_baseline")),
            ("in_place", in_place(in_place_s)), ("mixed", mixed(mixed_s)))
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(out) if out is not None else Path(tmp)
        reports = {}
        for name, sc in runs:
            if progress is not None:
                progress(name, sc)
            reports[name] = _run_one(sc, root / name, min(minute, sc.duration / 2))
    base = reports["baseline"]["peak_rss_mb"]
    for name in ("in_place", "mixed"):
        r = reports[name]
        r["peak_rss_vs_baseline"] = {k: round(r["peak_rss_mb"][k] / base[k], 3)
                                     for k in ("run", "planner")}
        r["tick_p99_last_vs_first"] = round(r["tick_p99_ms"]["last_minute"] /
                                            r["tick_p99_ms"]["first_minute"], 3)
    return {"runs": reports, "minute_s": minute}
