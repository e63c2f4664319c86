"""Ablations: each push alone, under each strategy (:mod:`pushsim.sim.config.strategy`).

Each (push, strategy) pair is its own run: the scenario with only that push, cut
``AFTER`` seconds after it (long enough for an uncaptured push to end in a fall).
The runs are independent and deterministic, so they are spread over worker
processes; the result does not depend on how many.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import as_completed
from dataclasses import dataclass
from pathlib import Path

from pushsim.sim.config.scenario import Model, Scenario
from pushsim.sim.config.strategy import STRATEGIES, Strategy

AFTER = 4.0  # [s] of run after each push


@dataclass(frozen=True)
class Outcome:
    """One (push, strategy) run."""

    strategy: Strategy
    index: int  # the push's index in the scenario
    survived: bool
    fall_time: float | None
    fall_reason: str | None
    response: str | None  # summary's classification (None: fell before it was measured)
    max_zmp_reference_shift: float | None
    footstep_change: list | None


def one_push(scenario: Scenario, index: int) -> Scenario:
    """The scenario with only push ``index``, ending ``AFTER`` s after it."""
    push = scenario.push[index]
    end = min(scenario.duration, push.start + push.duration + AFTER)
    return scenario.model_copy(update={"push": (push,), "duration": end})


def _run(scenario: Scenario, model: Model, strategy: Strategy, index: int) -> Outcome:
    from pushsim.sim.outputs.summary import push_response
    from pushsim.sim.plants.plant import simulate

    sc = one_push(scenario, index)
    result = simulate(sc, model, strategy)
    push = sc.push[0]
    r = push_response(result.trace, 0, push, sc.gait.step_time)
    return Outcome(strategy, index, not result.fell, result.fall_time, result.fall_reason,
                   r["response"], r["max_zmp_reference_shift"], r["footstep_change"])


def ablate(scenario: Scenario, model: Model, strategies=STRATEGIES, jobs: int | None = None,
           progress: Callable[[Outcome], None] | None = None) -> list[Outcome]:
    """All (strategy, push) runs, sorted by strategy (as given) then push."""
    pairs = [(s, i) for s in strategies for i in range(len(scenario.push))]
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(pairs)))
    out: list[Outcome] = []
    if jobs == 1:
        for s, i in pairs:
            out.append(_run(scenario, model, s, i))
            if progress is not None:
                progress(out[-1])
    else:
        from pushsim.sim.experiments.backends import worker_pool

        with worker_pool(jobs) as pool:  # stopped at once on Ctrl-C
            futures = [pool.submit(_run, scenario, model, s, i) for s, i in pairs]
            for f in as_completed(futures):
                out.append(f.result())
                if progress is not None:
                    progress(out[-1])
    order = {s: k for k, s in enumerate(strategies)}
    return sorted(out, key=lambda o: (order[o.strategy], o.index))


def check(scenario: Scenario, outcomes: list[Outcome]) -> list[str]:
    """What ``[expect.ablation]`` wanted and did not get (empty: held)."""
    want = scenario.expect.ablation
    failed: list[str] = []
    if want is None:
        return failed
    for o in outcomes:
        table = want.outcomes(o.strategy)
        if table is None:
            continue
        got = "survived" if o.survived else "fell"
        if table[o.index] != got:
            p = scenario.push[o.index]
            failed.append(f"ablation.{o.strategy}[{o.index}] ({p.magnitude:g} N*s at t = "
                          f"{p.start:g} s): expected {table[o.index]!r}, got {got!r}")
    return failed


def figure(scenario: Scenario, outcomes: list[Outcome], path: Path) -> Path:
    """Which strategy survives which impulse: one row per strategy, one mark per push."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    strategies = list(dict.fromkeys(o.strategy for o in outcomes))
    fig, ax = plt.subplots(figsize=(7.0, 0.7 + 0.6 * len(strategies)))
    for row, s in enumerate(strategies):
        for o in (o for o in outcomes if o.strategy == s):
            j = scenario.push[o.index].magnitude
            ax.plot(j, row, "o" if o.survived else "x", ms=9, mew=2,
                    color="tab:green" if o.survived else "tab:red")
    ax.set_yticks(range(len(strategies)), strategies)
    ax.set_ylim(-0.6, len(strategies) - 0.4)
    ax.set_xlabel("impulse [N·s]  (o survived, x fell)")
    ax.set_title(f"{scenario.name}: each push alone, per strategy")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
