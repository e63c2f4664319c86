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
