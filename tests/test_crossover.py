"""Crossover steps (``[planner] crossover``, strategy ``timing+crossover``): when
no clock has a solution for a push toward the stance side, the landing may cross behind
the stance foot, clear of its sole, and the swing goes around it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushsim.planner.qp import Landing, _landing_rows
from pushsim.planner.support import Sole
from pushsim.sim.config.scenario import PlannerOptions
from pushsim.sim.experiments.capability import base_scenario, make_push
from pushsim.sim.plants.lip import LipParams, run_lip
from pushsim.sim.robot.swing import Around, Swing

pytestmark = pytest.mark.slow  # whole-body runs: not in the fast tier

RIGHT = (0.0, -1.0, 0.0)  # toward the stance side: step 4 swings the left foot
DT = 0.002


def _lateral(impulse: float, timing: bool, crossover: bool):
    base, t_push = base_scenario(RIGHT)
    base = base.model_copy(update={"planner": PlannerOptions(timing=timing,
                                                             crossover=crossover)})
    return run_lip(base, LipParams(), pushes=(make_push(t_push, impulse, RIGHT),),
                   shadows=False)


def test_a_crossover_landing_keeps_the_clearance_and_the_summary_says_so():
    """40 N*s toward the stance side at the start of single support, two-LIP model (step
    timing alone falls at 22.5 N*s, see crossover_lateral): with crossover steps the left
    foot lands behind the right one, to its right, and the two soles stay 3 cm apart along
    the stance foot (the crossover region's clearance), and the run is survived.
    summary.json's planner.crossover (with crossover on, here by the strategy) says which
    steps crossed, and planner.timing is there too."""
    from pushsim.sim.outputs.summary import build_summary

    base, t_push = base_scenario(RIGHT)
    sc = base.model_copy(update={"push": (make_push(t_push, 40.0, RIGHT),)})
    run = _lateral(40.0, timing=True, crossover=True)
    assert not run.fell
    crossed = [p for _, p in run.trace.plans if p.crossover]
    assert crossed and {p.crossover for p in crossed} == {-1} and \
        {p.changed_step for p in crossed} == {4}
    opts = PlannerOptions()
    back, front = Sole().back, Sole().front
    feet = run.trace.feet
    k = int(np.argmax(np.any(feet[:, 0] != feet[0, 0], axis=1)))  # step 4's touch-down
    left, right = feet[k]
    assert left[1] < right[1] - 1e-3  # crossed: the left foot right of the right one
    gap = (right[0] - back) - (left[0] + front)  # right heel to left toe, along the feet
    assert gap >= opts.crossover_clearance - 1e-6
    assert right[1] - left[1] <= opts.max_crossing + 1e-6
    planner = build_summary(sc, "lip", run, 1.0, "timing+crossover")["planner"]
    assert planner["crossover"] == {"crossed_plans": len(crossed), "crossed_steps": [4],
                                    "regions": [-1]}
    assert "timing" in planner
    assert "crossover" not in build_summary(sc, "lip", run, 1.0, "timing")["planner"]


def test_crossover_region_rows():
    """The landing rows of the crossover region behind the stance foot admit exactly the
    landings at least clear_x behind it and at most max_crossing past its ankle."""
    land = Landing(np.array([0.0, 0.09]), np.array([0.0, -0.09]), 0.0, 1.0, region=-1)
    g, h = _landing_rows(land)
    rows = slice(8, 10)

    def ok(dx, dy):
        w_f = np.array([max(dx, 0), max(dy, 0), max(-dx, 0), max(-dy, 0)])
        return bool(np.all(g[rows] @ w_f <= h[rows] + 1e-12))

    assert ok(-0.25, -0.18 - 0.12)  # 0.25 behind, 0.12 past the ankle
    assert not ok(-0.24, -0.18)  # not clear of the sole along the foot
    assert not ok(-0.3, -0.18 - 0.13)  # too far past the ankle
    assert ok(-0.3, 0.0)  # behind and on its own side: also in the region


def test_the_swing_goes_around_the_stance_foot():
    """A swing from beside the stance foot to a landing behind and past it never brings
    its ankle into the box about the stance foot (both soles' lengths and widths plus the
    clearance), lands on its target at rest, and moves without a jump."""
    around = Around(0.0, -0.09, 0.0, 0.25, 0.15)
    sw = Swing(np.array([0.0, 0.09, 0.0]), 0.0, 0.6, around=around)
    target = np.array([-0.25, -0.2, 0.0])
    path = []
    for k in range(int(round(0.6 / DT))):
        p, _ = sw.step(k * DT, target, DT)
        path.append(p[:2] - [around.x, around.y])
    path = np.array(path)
    inside = (np.abs(path[:, 0]) < around.clear_x - around.slack) & \
        (np.abs(path[:, 1]) < around.clear_y - around.slack)
    assert not inside.any()
    assert sw.went_around
    np.testing.assert_allclose(path[-1] + [around.x, around.y], target[:2], atol=1e-9)
    step = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert step.max() < 3.0 * DT  # under 3 m/s: no jump


def test_a_swing_that_need_not_cross_is_unchanged():
    """``around`` changes nothing for a swing that stays on its side: the same path, bit
    for bit."""
    a = Swing(np.array([0.0, 0.09, 0.0]), 0.0, 0.5)
    b = Swing(np.array([0.0, 0.09, 0.0]), 0.0, 0.5, around=Around(0.0, -0.09, 0.0, 0.25, 0.15))
    target = np.array([0.2, 0.11, 0.1])
    for k in range(250):
        pa, za = a.step(k * DT, target, DT)
        pb, zb = b.step(k * DT, target, DT)
        assert np.array_equal(pa, pb) and za == zb
    assert not b.went_around


def test_crossover_options_are_validated():
    with pytest.raises(ValueError):
        PlannerOptions(crossover_clearance=0.0)
    with pytest.raises(ValueError):
        PlannerOptions(max_crossing=-0.1)
    assert math.isclose(PlannerOptions().crossover_clearance, 0.03)


def test_only_crossover_survives_crossover_lateral(tmp_path):
    """scenarios/crossover_lateral.toml: 30 N*s toward the stance side on the two-LIP model,
    between timing's capability there (22.5) and timing+crossover's (46.4): `pushsim
    ablate` finds every other strategy falling ([expect.ablation])."""
    import json

    from pushsim.sim.cli import main
    from pushsim.sim.config.resources import builtin_scenarios

    path = builtin_scenarios()["crossover_lateral"]
    assert main(["ablate", str(path), "--out", str(tmp_path), "--jobs", "2"]) == 0
    runs = json.loads((tmp_path / "ablation.json").read_text())["runs"]
    assert {r["strategy"]: r["survived"] for r in runs} == {
        "stabilizer": False, "zmp": False, "full": False, "timing": False,
        "timing+crossover": True, "hip": False,  # hip: full on the two-LIP model
        "reach": False, "fast": False, "all": True,  # all: with crossover steps
        "capture": True}


def test_the_robot_crossing_and_retiming_is_deterministic_in_lockstep():
    """The whole-body robot re-timing and crossing its steps (16 N*s toward the stance side
    at the start of single support, timing+crossover): two lockstep runs are the same, bit
    for bit, the re-timed clock, the crossing plans and the legs' motion included."""
    from pushsim.sim.plants.wholebody import run_mujoco

    base, t_push = base_scenario(RIGHT, after=0.8)
    sc = base.model_copy(update={"planner": PlannerOptions(timing=True, crossover=True),
                                 "push": (make_push(t_push, 16.0, RIGHT),)})
    a, b = run_mujoco(sc, shadows=False), run_mujoco(sc, shadows=False)
    assert any(p.crossover for _, p in a.trace.plans)
    assert a.timing.retimes and a.timing == b.timing
    assert [p.crossover for _, p in a.trace.plans] == [p.crossover for _, p in b.trace.plans]
    for name in ("p_ref", "p_mod", "xi_act", "feet"):
        np.testing.assert_array_equal(getattr(a.trace, name), getattr(b.trace, name))
    np.testing.assert_array_equal(a.wholebody.com, b.wholebody.com)
