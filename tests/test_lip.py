"""The two-LIP error model (pushsim run --model lip): the issue's must-shows as tests."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from pushsim.planner.support import Foot, Sole, polygon
from pushsim.sim.cli import main
from pushsim.sim.experiments.capability import base_scenario
from pushsim.sim.lip import run_lip, timing_of
from pushsim.sim.outputs.summary import build_summary
from pushsim.sim.resources import SCENARIO_DIR
from pushsim.sim.scenario import Push, load_scenario

SCENARIOS = sorted((SCENARIO_DIR).glob("*.toml"))
LIP_SCENARIOS = [p for p in SCENARIOS if tomllib.loads(p.read_text()).get("model") == "lip"]


@pytest.fixture(scope="module")
def in_place():
    """44 steps on the spot, no push (scenarios/walk_in_place.toml on the LIP model)."""
    sc = load_scenario(SCENARIO_DIR / "walk_in_place.toml")
    return sc, run_lip(sc)


def test_no_push_no_footstep_change(in_place):
    sc, run = in_place
    assert not run.fell and run.steps_taken == 44
    assert np.all(run.trace.delta == 0.0)  # exactly, by the l1 term
    assert all(r.status == "solved" for r in run.trace.replans)
    assert len(run.trace.replans) >= 3000


def test_no_push_zmp_inside_support_every_millisecond(in_place):
    sc, run = in_place
    tr, timing, sole = run.trace, timing_of(sc), Sole()
    worst = -np.inf
    for k in range(0, len(tr.t)):
        ph = timing.phase_at(float(tr.t[k]))
        left, right = Foot(*tr.feet[k, 0]), Foot(*tr.feet[k, 1])
        feet = ((left if ph.stance == 1 else right),) if ph.kind == "ss" else (left, right)
        poly = polygon(feet, sole)
        edges = np.roll(poly, -1, axis=0) - poly
        rel = tr.p_ref[k] - poly
        # signed distance outside each edge (CCW polygon: inside has cross >= 0)
        out = -(edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0]) / np.linalg.norm(edges, axis=1)
        worst = max(worst, float(out.max()))
    unpolished = sum(not p.polished for _, p in tr.plans)
    assert worst <= (1e-6 if unpolished == 0 else 2e-4), (worst, unpolished)


def test_no_push_dcm_bounded_and_the_plan_continuous(in_place):
    sc, run = in_place
    tr = run.trace
    assert np.max(np.abs(tr.xi_des[:, 0])) < 0.02
    assert np.max(np.abs(tr.xi_des[:, 1])) < 0.12
    np.testing.assert_array_equal(tr.xi_des, tr.xi_act)  # no push: nothing to stabilize
    jumps = np.linalg.norm(np.diff(tr.p_ref, axis=0), axis=1)
    assert jumps.max() < 2e-3  # re-plans start from the ZMP state in force: no steps


@pytest.mark.parametrize("path", LIP_SCENARIOS, ids=[p.stem for p in LIP_SCENARIOS])
def test_lip_scenario_expectations_hold(path, tmp_path):
    """Every scenario written for the LIP model runs as a test through its [expect] table."""
    assert main(["run", str(path), "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["model"] == "lip" and summary["expectations"]["held"]
    assert (tmp_path / "figures" / "timeseries.png").stat().st_size > 10_000


def test_summary_has_the_contract_keys(tmp_path):
    sc, t = base_scenario(impulse=30.0, after=2.0)
    run = run_lip(sc)
    s = build_summary(sc, "lip", run, run.wall_time)
    for key in ("scenario", "model", "fell", "fall_time", "sim_time", "wall_time",
                "realtime_factor", "steps_taken", "planner", "pushes", "expectations"):
        assert key in s
    for key in ("solver", "replans", "failures", "qp_solve_ms", "cycle_ms"):
        assert key in s["planner"]
    push = s["pushes"][0]
    assert push["response"] == "zmp" and push["survived"] is True
    for key in ("t", "impulse", "direction", "max_virtual_zmp", "max_zmp_reference_shift",
                "footstep_change"):
        assert key in push


def test_footstep_optimization_off_cannot_beat_the_no_step_limit():
    """45 N*s is above the ankle-only limit (40 N*s): no steps, no survival; with steps, yes."""
    off, t = base_scenario(footsteps=False)
    push = Push(t=t, impulse=45.0)
    assert run_lip(off, pushes=(push,)).fell
    on, _ = base_scenario(footsteps=True)
    run = run_lip(on, pushes=(Push(t=t, impulse=47.5),))
    assert not run.fell  # the capability target (75 % of 63.4 N*s)


def test_push_beyond_capability_is_a_clean_fall(tmp_path):
    sc, t = base_scenario(impulse=90.0)
    run = run_lip(sc)
    assert run.fell and run.fall_time is not None and t < run.fall_time < t + 1.5
    assert "not capturable" in run.fall_reason
    assert np.all(np.isfinite(run.trace.xi_act))
    s = build_summary(sc, "lip", run, run.wall_time)
    assert s["fell"] is True and s["pushes"][0]["survived"] is False


def test_lockstep_runs_are_identical():
    sc, t = base_scenario(impulse=42.0, after=2.5)
    a, b = run_lip(sc), run_lip(sc)
    for name in ("p_ref", "p_mod", "virt", "xi_act", "feet", "delta"):
        np.testing.assert_array_equal(getattr(a.trace, name), getattr(b.trace, name))
    sa = build_summary(sc, "lip", a, 1.0)
    sb = build_summary(sc, "lip", b, 1.0)
    for s in (sa, sb):
        for k in ("qp_solve_ms", "cycle_ms"):
            s["planner"].pop(k)
    assert sa == sb
