"""IHMC's push-recovery CI protocol as a benchmark (``pushsim protocol ihmc``).

IHMC open-robotics-software tests its walking controller in CI with pushes while walking
(``AvatarQuickPushRecoveryWalkingTest``; the robot's subclass, e.g. Atlas's, sets the
change of velocity each test must survive). The robot walks forward with 0.3 m steps; a
push is a constant force of ``dv * m / 0.05 s`` for 50 ms, starting a fraction of the
nominal swing after the left foot lifts; each test applies three pushes in three left
swings, the robot walking 4 more steps after each. The long-push test
(``AvatarLongPushRecoveryWalkingTest``) holds one push for 0.8 of a right swing, from 10 %
into it, and walks 8 more steps.

Here each test is a scenario (:func:`scenario_of`): walking at 0.4 m/s (0.3 m steps of
0.75 s), the pushes in gait terms (``step``, ``at``, ``dv``, ``profile = "constant"``,
``frame = "heading"``) in left-swing steps 6, 12 and 18 (the long push in right-swing
step 7), on the robot's clock (``clock = "robot"``): as in IHMC's tests, a push starts
its fraction of the nominal swing after the robot's own swing of that step begins,
however far a re-timed step (the timing layer's shorter swings) has moved the robot
off the nominal schedule. A test's pushes keep IHMC's relative sizes (the late
push of the outward and forward tests is 0.6 of the others); :func:`threshold` bisects
one scale on all of them, in units of Atlas's CI figure, and reports the largest change
of velocity whose every push is survived.

One threshold of the whole-body robot is a sensitive measurement: a change far smaller
than a push (a few millimetres of swing height) can move it by several bisection steps.
:func:`run_protocol` with ``spread`` > 1 measures each test again with every push's start
moved within ``JITTER`` of the swing (uniform, from the variant's number; variant 0 is
IHMC's timing), and reports the thresholds' median and range (:func:`spread_of`).

Directions are IHMC's, in the walking heading: inward is toward the stance foot (right,
while the left swings), outward toward the swing foot.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from pushsim.sim.config import bounds
from pushsim.sim.config.scenario import Model, Preset, Profile, Scenario, parse_scenario
from pushsim.sim.config.strategy import Strategy

STEP_TIME = 0.75  # [s] this robot's nominal step; 0.3 m steps at VX
VX = 0.4  # [m/s]
QUICK_STEPS = (6, 12, 18)  # the left swings pushed (left swings in even steps)
LONG_STEP = 7  # the right swing pushed by the long push
QUICK_DURATION = 0.05  # [s] IHMC's pushDuration
LONG_SHARE = 0.8  # the long push lasts this share of the swing
# a spread variant moves each push's start by up to this share of the nominal swing
# (15 ms of this gait's 0.5 s swing): IHMC's own tests push at "different times"
JITTER = 0.03


@dataclass(frozen=True)
class Test:
    """One of IHMC's push tests.

    Attributes:
        name: The test's name here.
        source: The IHMC test method it follows.
        direction: The pushes' direction in the walking heading.
        pushes: Per push, (fraction of the swing it starts at, size relative to ``dv``).
        atlas: Atlas's CI change of velocity for the test [m/s].
        valkyrie: Valkyrie's [m/s] (None: no such test for it).
        long: The long push: one push lasting ``LONG_SHARE`` of a right swing.
        steps_after: Steps walked after the last push.
    """

    name: str
    source: str
    direction: tuple[float, float, float]
    pushes: tuple[tuple[float, float], ...]
    atlas: float
    valkyrie: float | None
    long: bool = False
    steps_after: int = 4


# IHMC's tests and its robots' figures (AvatarQuickPushRecoveryWalkingTest and
# AvatarLongPushRecoveryWalkingTest; AtlasQuickPushRecoveryWalkingTest,
# ValkyrieQuickPushRecoveryWalkingTest, AtlasLongPushRecoveryWalkingTest)
IHMC: tuple[Test, ...] = (
    Test("inward", "testInwardPushLeftAtDifferentTimes", (0.0, -1.0, 0.0),
         ((0.45, 1.0), (0.2, 1.0), (0.7, 1.0)), 0.3, 0.25),
    Test("outward", "testOutwardPushLeftSwingAtDifferentTimes", (0.0, 1.0, 0.0),
         ((0.45, 1.0), (0.2, 1.0), (0.65, 0.6)), 0.6, 0.45),
    Test("backward", "testBackwardPushInLeftSwingAtDifferentTimes", (-1.0, 0.0, 0.0),
         ((0.45, 1.0), (0.2, 1.0), (0.7, 1.0)), 0.8, 0.7),
    Test("forward", "testForwardPushInLeftSwingAtDifferentTimes", (1.0, 0.0, 0.0),
         ((0.5, 1.0), (0.1, 1.0), (0.8, 0.6)), 0.8, 0.7),
    # the long push in a right swing: inward is toward the left (stance) foot
    Test("long_inward", "testInwardPushInSwing", (0.0, 1.0, 0.0), ((0.1, 1.0),), 0.45, None,
         long=True, steps_after=8),
    Test("long_outward", "testOutwardPushInSwing", (0.0, -1.0, 0.0), ((0.1, 1.0),), 0.35,
         None, long=True, steps_after=8),
    Test("long_backward", "testBackwardPushInSwing", (-1.0, 0.0, 0.0), ((0.1, 1.0),), 1.3,
         None, long=True, steps_after=8),
    Test("long_forward", "testForwardPushInSwing", (1.0, 0.0, 0.0), ((0.1, 1.0),), 1.2, None,
         long=True, steps_after=8),
)
TESTS = {t.name: t for t in IHMC}


def max_scale(test: Test) -> float:
    """The largest scale a scenario allows: its largest push at ``bounds.MAX_DV``."""
    return bounds.MAX_DV / (test.atlas * max(rel for _, rel in test.pushes))


def starts(test: Test, variant: int = 0) -> tuple[float, ...]:
    """Each push's start as a share of its swing: IHMC's (variant 0), or moved.

    Variant k > 0 moves each start by a uniform draw within ±``JITTER`` (a generator
    seeded by the variant and the test's place in ``IHMC``, so each is reproducible),
    kept within [0, 0.9] of the swing.
    """
    given = tuple(at for at, _ in test.pushes)
    if variant == 0:
        return given
    import numpy as np

    rng = np.random.default_rng([variant, IHMC.index(test)])
    moved = np.clip(np.array(given) + rng.uniform(-JITTER, JITTER, len(given)), 0.0, 0.9)
    return tuple(round(float(x), 4) for x in moved)


def scenario_table(test: Test, scale: float, profile: Profile = "constant",
                   robot: Preset = "ideal", variant: int = 0) -> dict[str, Any]:
    """The test as a scenario file's table, its pushes ``scale`` times Atlas's change of velocity.

    ``profile``: IHMC's constant force, or the half sine of the same impulse and length;
    ``robot``: the robot's realism preset; ``variant``: the pushes' starts (:func:`starts`).
    """
    gait = {"step_time": STEP_TIME, "commands": [{"t": 0.0, "vx": VX}]}
    single = STEP_TIME - 0.25  # the default double support
    steps = (LONG_STEP,) if test.long else QUICK_STEPS
    duration = LONG_SHARE * single if test.long else QUICK_DURATION
    pushes = [{"step": k, "at": at, "dv": min(bounds.MAX_DV, scale * test.atlas * rel),
               "duration": duration,
               "profile": profile, "direction": list(test.direction), "frame": "heading",
               "clock": "robot"}
              for k, at, (_, rel) in zip(steps, starts(test, variant), test.pushes,
                                         strict=True)]
    end = 1.0 + (steps[-1] + 1 + test.steps_after) * STEP_TIME + 1.0
    varied = "" if variant == 0 else f", its pushes' starts moved (spread variant {variant})"
    return {"name": f"ihmc_{test.name}", "description": f"IHMC's {test.source} at "
            f"{scale:g} x Atlas's {test.atlas:g} m/s{varied}", "duration": end, "gait": gait,
            "robot": {"preset": robot}, "push": pushes}


def scenario_of(test: Test, scale: float, profile: Profile = "constant",
                robot: Preset = "ideal", variant: int = 0) -> Scenario:
    """The test as a scenario (:func:`scenario_table`, parsed and validated)."""
    return parse_scenario(scenario_table(test, scale, profile, robot, variant),
                          f"ihmc {test.name}")


def _toml_value(v: Any) -> str:
    """One value in TOML: a string, bool, number, list or inline table."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # a JSON string is a TOML basic string
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"no TOML for {type(v).__name__}")


def scenario_toml(table: dict[str, Any], comment: str = "") -> str:
    """A scenario table as a TOML file that ``pushsim run`` reads back to the same scenario.

    Scalars first, then each sub-table, then each array of tables (``[[push]]``);
    ``comment`` opens the file as ``#`` lines.
    """
    lines = [f"# {c}".rstrip() for c in comment.splitlines()]
    scalars = {k: v for k, v in table.items() if not isinstance(v, dict | list)}
    lines += [f"{k} = {_toml_value(v)}" for k, v in scalars.items()]
    for k, v in table.items():
        if isinstance(v, dict):
            lines += ["", f"[{k}]", *(f"{kk} = {_toml_value(x)}" for kk, x in v.items())]
    for k, v in table.items():
        if isinstance(v, list):
            for item in v:
                lines += ["", f"[[{k}]]", *(f"{kk} = {_toml_value(x)}" for kk, x in item.items())]
    return "\n".join(lines) + "\n"


def lip_bounds(test: Test, strategy: Strategy = "full", profile: Profile = "constant"
               ) -> dict[str, Any]:
    """The two-LIP model's bound on each of the test's pushes, and the scale they allow.

    Each push's bound is the largest change of velocity along it that the LIP walking the
    test's gait unpushed up to it can capture (:func:`pushsim.planner.limits.gait_bounds`,
    every landing after it changed within the strategy's step region), with step timing
    when the strategy re-times (:func:`pushsim.planner.limits.timing_bounds`, its swing
    lengths: none longer than the gait's with ``speed_up_only``), for a push of this
    profile and length. ``scale``: the largest scale (in
    Atlas's units) whose pushes are each within their bounds; a threshold above it is out
    of the LIP's reach with this strategy's region and swing limits.
    """
    from pushsim.planner.limits import gait_bounds, push_factor, timing_bounds
    from pushsim.planner.planner import MIN_REMAINING, SWING_CANDIDATES
    from pushsim.sim.config.gait import options_of, step_limits
    from pushsim.sim.config.strategy import apply
    from pushsim.sim.experiments.probe import LipSnapshot
    from pushsim.sim.plants.lip import LipParams
    from pushsim.sim.robot.model import MASS

    sc = scenario_of(test, 1.0, profile)
    planned = apply(sc, strategy)[0]
    region = step_limits(planned)
    op = options_of(planned, LipParams().omega)
    omega = op.omega
    longest = planned.gait.step_time - planned.gait.double_support_time if op.speed_up_only \
        else op.max_swing  # speed-up only: no swing longer than the gait's
    swings = [x for x in SWING_CANDIDATES if op.min_swing - 1e-9 <= x <= longest + 1e-9]
    dss = sorted({planned.gait.double_support_time, op.min_double_support})
    per_push = []
    times = tuple(p.start for p in sc.push)
    snap = LipSnapshot(sc.replace(push=[]), "full", max(times), record=times)  # one walk
    for push, t, (_, rel) in zip(sc.push, times, test.pushes, strict=True):
        xi0, feet, _ = snap.recorded[t]
        u = push.direction[:2]
        if op.timing:
            kick = timing_bounds(MASS, omega, snap.timing, t, feet, xi0, u, swings, dss,
                                 op.freeze + MIN_REMAINING, **region)
        else:
            kick = gait_bounds(MASS, omega, snap.timing, t, feet, xi0, u, **region)
        dv = kick.steps / push_factor(push.duration, omega, push.profile) / MASS
        per_push.append({"t": t, "dv_bound": round(dv, 4),
                         "scale": round(dv / (test.atlas * rel), 4)})
    scale = min(p["scale"] for p in per_push)
    return {"pushes": per_push, "scale": scale, "dv": round(scale * test.atlas, 4),
            "region": dict(region), "swings": swings if op.timing else None}


def threshold(test: Test, model: Model = "lip", strategy: Strategy = "full",
              tol: float = 0.05, profile: Profile = "constant", robot: Preset = "ideal",
              progress: Callable[[float, bool], None] | None = None,
              bound: bool = True, variant: int = 0) -> dict[str, Any]:
    """Bisect the test's scale (in Atlas's units) to ``tol``: the largest survived.

    A probe is the whole scenario run on ``model``: survived when the robot walks to its
    end without falling. The bracket starts at Atlas's figure (scale 1) and doubles while
    survived, up to :func:`max_scale`. ``lip_bound``: the two-LIP model's bound on the
    test with this strategy's step region and swing limits (:func:`lip_bounds`; None
    with ``bound`` false). ``variant``: the pushes' starts (:func:`starts`).
    """
    from pushsim.sim.plants.plant import simulate

    top = max_scale(test)
    wall0 = time.perf_counter()
    probes: list[tuple[float, bool]] = []

    def probe(scale: float) -> bool:
        ok = not simulate(scenario_of(test, scale, profile, robot, variant), model,
                          strategy, shadows=False).fell
        probes.append((scale, ok))
        if progress is not None:
            progress(scale, ok)
        return ok

    lo, hi = 0.0, min(1.0, top)
    while probe(hi):  # raise the top until a probe falls
        lo = hi
        if hi >= top:  # survived the largest push a scenario allows: no failed scale
            break
        hi = min(2.0 * hi, top)
    failed: float | None = None if lo >= top else hi
    while failed is not None and failed - lo > tol:
        mid = 0.5 * (lo + failed)
        if probe(mid):
            lo = mid
        else:
            failed = mid
    return {"test": test.name, "source": test.source, "model": model, "strategy": strategy,
            "profile": profile, "robot": robot, "tol": tol, "scale": lo, "failed_scale": failed,
            "dv": round(lo * test.atlas, 4), "failed_dv": None if failed is None else
            round(failed * test.atlas, 4), "atlas": test.atlas, "valkyrie": test.valkyrie,
            "of_atlas": round(lo, 4), "probes": probes, "test_spec": asdict(test),
            "variant": variant, "starts": list(starts(test, variant)),
            "lip_bound": lip_bounds(test, strategy, profile) if bound else None,
            "wall_time": round(time.perf_counter() - wall0, 2)}


def _one(args: tuple) -> dict[str, Any]:
    """A worker's task: one test's threshold, in one variant of its pushes' starts."""
    name, model, strategy, tol, profile, robot, variant = args
    return threshold(TESTS[name], model, strategy, tol, profile, robot,
                     bound=variant == 0, variant=variant)


def spread_of(scales: list[float]) -> dict[str, Any]:
    """The thresholds of one test's variants (in Atlas's units): median, range, each."""
    from statistics import median

    return {"variants": len(scales), "jitter": JITTER, "scales": scales,
            "median": median(scales), "min": min(scales),
            "max": max(scales)}


def run_protocol(names: tuple[str, ...], model: Model = "lip", strategy: Strategy = "full",
                 tol: float = 0.05, profile: Profile = "constant", robot: Preset = "ideal",
                 jobs: int = 1, backend: str = "local", address: str | None = None,
                 done: Callable[[dict[str, Any]], None] | None = None,
                 spread: int = 1) -> list[dict[str, Any]]:
    """Every test's threshold, in ``names``' order; tests run in parallel on ``jobs``.

    Each test is deterministic and independent of the others, so the backends and the
    number of workers give the same thresholds (``done`` is called as each bisection
    finishes). With ``spread`` > 1 each test is bisected in ``spread`` variants of its
    pushes' starts (:func:`starts`); its record is variant 0's (IHMC's timing) with
    ``"spread"`` (:func:`spread_of`) added.
    """
    tasks = [(n, model, strategy, tol, profile, robot, v) for n in names
             for v in range(spread)]
    runs: dict[tuple[str, int], dict[str, Any]] = {}

    def finished(r: dict[str, Any]) -> None:
        runs[r["test"], r["variant"]] = r
        if done is not None:
            done(r)

    if backend == "ray":
        from pushsim.sim.experiments.backends import connect_ray

        ray = connect_ray(address, jobs)
        remote = ray.remote(num_cpus=1)(_one)
        pending = [remote.remote(t) for t in tasks]
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                finished(ray.get(ready[0]))
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
        finally:
            if not address:
                ray.shutdown()
    elif jobs <= 1 or len(tasks) == 1:
        for t in tasks:
            finished(_one(t))
    else:
        from concurrent.futures import as_completed

        from pushsim.sim.experiments.backends import worker_pool

        with worker_pool(min(jobs, len(tasks))) as pool:
            for f in as_completed([pool.submit(_one, t) for t in tasks]):
                finished(f.result())
    results = []
    for n in names:
        r = runs[n, 0]
        if spread > 1:
            variants = [runs[n, v] for v in range(spread)]
            r = {**r, "spread": {**spread_of([x["scale"] for x in variants]),
                                 "starts": [x["starts"] for x in variants]}}
        results.append(r)
    return results


def figure(series: dict[str, list[dict[str, Any]]], path, title: str):
    """Δv survived per test, for each labelled set of results, beside IHMC's CI figures.

    Each set holds the same tests in the same order; a test survived up to the largest
    push a scenario allows is marked "≥"; a dotted tick of the set's colour marks its
    two-LIP bound (``lip_bound``), where given.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    first = next(iter(series.values()))
    names = [r["test"].replace("_", " ") for r in first]
    bars = [*series.items(), ("Atlas (IHMC CI)", [{"dv": r["atlas"]} for r in first]),
            ("Valkyrie (IHMC CI)", [{"dv": r["valkyrie"] or 0.0} for r in first])]
    colours = ["tab:blue", "tab:cyan", "tab:purple", "tab:orange", "tab:red", "tab:brown",
               "tab:green", "tab:olive"][:len(series)] + ["0.45", "0.75"]
    width = 0.8 / len(bars)
    x = np.arange(len(first))
    fig, ax = plt.subplots(figsize=(1.2 * len(first) + 2.5, 3.8))
    for k, ((label, results), colour) in enumerate(zip(bars, colours, strict=True)):
        at = x - 0.4 + (k + 0.5) * width
        ax.bar(at, [r["dv"] for r in results], width, label=label, color=colour)
        for i, r in enumerate(results):
            if r.get("failed_dv", 0.0) is None:  # survived the largest push allowed
                ax.annotate("≥", (at[i], r["dv"]), ha="center", va="bottom", fontsize=8)
            bound = r.get("lip_bound")
            if bound is not None:  # the LIP's bound with this strategy: a tick over the bar
                ax.hlines(bound["dv"], at[i] - 0.45 * width, at[i] + 0.45 * width,
                          colors=colour, linewidth=2.0, linestyles=":")
    ax.plot([], [], color="0.2", linewidth=2.0, linestyle=":",
            label="the LIP's bound (each strategy's colour)")
    ax.set_xticks(x, names, rotation=20)
    ax.set_ylabel("Δv survived [m/s]")
    ax.set_title(title, fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
