"""Capability bisection (sim/experiments/capability.py): brackets, growing the range, the
base scenario."""

from __future__ import annotations

import pytest

from pushsim.sim.experiments.capability import base_scenario, bisect


def test_bisection_brackets_the_threshold():
    lo, hi, probes = bisect(lambda j: j < 37.3, tol=0.25)
    assert lo < 37.3 <= hi and hi - lo <= 0.25
    assert probes[0] == (120.0, False)  # the first probe is the top of the range


def test_bisection_raises_the_top_until_a_probe_fails():
    lo, hi, probes = bisect(lambda j: j < 300.0, hi=120.0, tol=1.0)
    assert lo < 300.0 <= hi
    assert [p for p, _ in probes[:3]] == [120.0, 240.0, 480.0]


def test_base_scenario_pushes_at_the_start_of_single_support():
    sc, t = base_scenario(direction=(0.0, 1.0, 0.0), footsteps=False, impulse=12.0)
    assert t == pytest.approx(sc.gait.step_start(4) + sc.gait.double_support_time)
    assert sc.push[0].t == t and sc.push[0].magnitude == pytest.approx(12.0)
    assert sc.push[0].direction == (0.0, 1.0, 0.0)
    assert sc.planner.footstep_optimization is False


def test_make_push_gives_the_profile_asked():
    from pushsim.sim.experiments.capability import make_push

    const = make_push(5.0, 20.0, profile="constant")
    assert const.profile == "constant" and const.peak == pytest.approx(20.0 / 0.05)
    rigid = make_push(5.0, 20.0, peak=1000.0, profile="constant")
    assert rigid.duration == pytest.approx(0.02) and rigid.peak == pytest.approx(1000.0)


@pytest.mark.slow
def test_capability_with_a_constant_push_is_under_its_own_bound(tmp_path):
    """``capability --profile constant`` on the two-LIP model: the JSON names the profile
    and its bounds, and the push survived is under the constant push's bound."""
    import json

    from pushsim.sim.cli import main

    path = tmp_path / "cap.json"
    assert main(["capability", "--profile", "constant", "--tol", "2", "--json", str(path)]) == 0
    doc = json.loads(path.read_text())
    assert doc["profile"] == "constant" and "lip_limits_50ms_half_sine" not in doc
    bound = doc["lip_limits_50ms_constant"]
    assert bound["no_step"] * 0.5 < doc["survived_impulse"] <= bound["steps"]
