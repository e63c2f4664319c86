"""Step timing: with ``[planner] timing`` on, the planner re-times the step in
force when the strict QP has no solution on the clock in force; never otherwise."""

from __future__ import annotations

import numpy as np
import pytest

from pushsim.sim.config.scenario import PlannerOptions, load_scenario
from pushsim.sim.experiments.capability import base_scenario, make_push
from pushsim.sim.plants.lip import LipParams, run_lip

pytestmark = pytest.mark.slow  # whole-body runs: not in the fast tier


def _forward(impulse: float, timing: bool):
    base, t_push = base_scenario()
    base = base.model_copy(update={"planner": PlannerOptions(timing=timing)})
    return run_lip(base, LipParams(), pushes=(make_push(t_push, impulse),), shadows=False)


def test_a_forward_push_beyond_fixed_timing_shortens_the_swing():
    """75 N*s forward at the start of single support of step 4, on the two-LIP model: with
    the paper's fixed clock the limit is 62.8 N*s and it falls; re-timed, step 4's single
    support is cut (0.5 s nominal) and it is survived. Every phase of the clock as it ran
    keeps its bounds: single support 0.3-1.0 s, double support at least 0.1 s."""
    assert _forward(75.0, timing=False).fell
    run = _forward(75.0, timing=True)
    assert not run.fell
    tm = run.timing
    assert tm.retimes and tm.retimes[0].step == 4 and tm.retimes[0].single_support < 0.5
    assert any(p.timing is not None for _, p in run.trace.plans)
    opts = PlannerOptions()
    for t in run.trace.t[::5]:  # every 10 ms of the run
        ph = tm.phase_at(float(t))
        if ph.kind == "ss":
            assert opts.min_swing - 1e-9 <= ph.t1 - ph.t0 <= opts.max_swing + 1e-9
        elif ph.kind == "ds" and ph.step < 30:
            assert ph.t1 - ph.t0 >= opts.min_double_support - 1e-9


@pytest.mark.parametrize("name, push", [("walk_in_place", None), ("walk_forward", None),
                                        ("walk_in_place", 30.0)])
def test_no_timing_or_crossing_without_a_push_the_clock_cannot_meet(name, push):
    """Unpushed, and with a push the fixed clock handles (30 N*s forward at the start of
    single support, on the spot), timing and crossover steps on change nothing over 12
    steps: no re-time, no crossing, and the run is the fixed clock's, bit for bit."""
    base = load_scenario(name)
    sc = base.replace(duration=12.0, push=[], expect={},
                      gait=base.gait.model_dump() | {"steps": 12})
    if push is not None:
        k = 8
        sc = sc.with_push(t=sc.gait.step_start(k) + sc.gait.double_support_time,
                          impulse=push, duration=0.05)
    on = sc.model_copy(update={"planner": PlannerOptions(timing=True, crossover=True)})
    a = run_lip(sc, LipParams(), shadows=False)
    b = run_lip(on, LipParams(), shadows=False)
    assert not b.fell and b.timing.retimes == ()
    assert all(p.timing is None and p.crossover == 0 for _, p in b.trace.plans)
    np.testing.assert_array_equal(a.trace.p_ref, b.trace.p_ref)
    np.testing.assert_array_equal(a.trace.xi_des, b.trace.xi_des)


def test_timing_bounds_are_validated():
    with pytest.raises(ValueError, match="min_swing"):
        PlannerOptions(min_swing=0.8, max_swing=0.5)
    with pytest.raises(ValueError):
        PlannerOptions(min_swing=0.15)
    assert PlannerOptions(min_swing=0.2).min_swing == 0.2  # the strategies fast and all


def test_a_push_beyond_0_3_s_swings_is_survived_with_0_2_s_swings():
    """100 N*s forward at the start of single support of step 4 (two-LIP model): re-timed
    down to 0.3 s it falls; down to 0.2 s (strategy fast) step 4's swing is cut to 0.2 s
    and it is survived, every swing of the clock as it ran at least 0.2 s."""
    base, t_push = base_scenario()

    def run(min_swing: float):
        sc = base.model_copy(update={"planner": PlannerOptions(timing=True,
                                                               min_swing=min_swing)})
        return run_lip(sc, LipParams(), pushes=(make_push(t_push, 100.0),), shadows=False)

    assert run(0.3).fell
    fast = run(0.2)
    assert not fast.fell
    first = fast.timing.retimes[0]
    assert first.step == 4 and first.single_support == pytest.approx(0.2)
    for t in fast.trace.t[::5]:
        ph = fast.timing.phase_at(float(t))
        if ph.kind == "ss":
            assert ph.t1 - ph.t0 >= 0.2 - 1e-9


def test_summary_says_what_was_retimed(tmp_path):
    """summary.json's planner.timing (only with timing on): the re-timed steps, how many
    plans came re-timed, and how many came too late to be used (counted, not hidden)."""
    import json

    import pushsim

    doc = tmp_path / "retimed.toml"
    doc.write_text('name = "retimed"\nduration = 8.0\nmodel = "lip"\n'
                   "[gait]\nsteps = 8\n[planner]\ntiming = true\n"
                   "[[push]]\nt = 4.25\nimpulse = 75.0\nduration = 0.05\n")
    summary = pushsim.run(doc, out=tmp_path / "out", log=False)
    timing = summary["planner"]["timing"]
    assert not summary["fell"]
    assert timing["retimed_steps"][0]["step"] == 4
    assert timing["retimed_steps"][0]["single_support"] < 0.5
    assert timing["retimed_plans"] >= 1 and timing["late"] >= 0
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["planner"] == \
        summary["planner"]



def test_only_step_timing_survives_timing_forward(tmp_path):
    """scenarios/timing_forward.toml: 58 N*s forward at the start of single support, between
    the robot's full (48.3) and timing (63.3) capabilities: `pushsim ablate` finds the
    paper's full optimization falling and full plus step timing surviving, with crossover
    steps too ([expect.ablation])."""
    import json

    from pushsim.sim.cli import main
    from pushsim.sim.config.resources import builtin_scenarios

    path = builtin_scenarios()["timing_forward"]
    # the stabilizer and ZMP re-planning, weaker than full (test_ablate), are left out (CI time)
    assert main(["ablate", str(path), "--out", str(tmp_path), "--jobs", "2",
                 "--strategies", "full,timing,timing+crossover"]) == 0
    runs = json.loads((tmp_path / "ablation.json").read_text())["runs"]
    assert {r["strategy"]: r["survived"] for r in runs} == {
        "full": False, "timing": True, "timing+crossover": True}


def test_a_map_probe_with_timing_agrees_with_the_full_run():
    """The map's two-LIP probe decides a push early once the DCM leaves the fixed clock's
    capture region; with step timing a re-timed step captures beyond it, so that check is
    off: on the spot, 75 N*s forward at the start of single support of the map's step is
    survived in the probe as in the full run (it was called fallen: the map said 64.6)."""
    from pushsim.sim.config.scenario import Push
    from pushsim.sim.experiments import pushmap
    from pushsim.sim.experiments.probe import PUSH_DURATION, LipSnapshot

    sc = pushmap.probe_scenario(load_scenario("walk_in_place"))
    t = pushmap.phase_time(sc, pushmap.push_step(sc), "ss_start")
    push = Push(t=t, impulse=75.0, duration=PUSH_DURATION, direction=[1.0, 0.0, 0.0])
    assert not run_lip(sc.replace(push=[push.model_dump()]), LipParams(), shadows=False,
                       strategy="timing").fell
    assert LipSnapshot(sc, "timing", t).probe(push)
    assert not LipSnapshot(sc, "full", t).probe(push)


def test_the_timing_bench_has_pushes_only_re_timing_survives():
    """``pushsim bench planner --strategy timing`` adds pushes beyond fixed timing's
    forward limit (62.8 N*s on the two-LIP model), so that its timing searches are measured."""
    from pushsim.sim.experiments.bench import bench_scenario

    full, timing = bench_scenario(), bench_scenario(strategy="timing")
    assert not full.planner.timing and timing.planner.timing
    assert max(p.impulse for p in full.push) < 62.8 < max(p.impulse for p in timing.push)
    assert timing.duration > timing.push[-1].t + 4 * timing.gait.step_time
    with pytest.raises(ValueError, match="strategy"):
        bench_scenario(strategy="zmp")
