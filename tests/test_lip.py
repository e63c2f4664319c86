"""The two-LIP error model (pushsim run --model lip): what it must show, as tests."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from pushsim.planner.support import Foot, Sole, polygon
from pushsim.sim.cli import main
from pushsim.sim.config.gait import timing_of
from pushsim.sim.config.resources import SCENARIO_DIR
from pushsim.sim.config.scenario import Push, load_scenario
from pushsim.sim.experiments.capability import base_scenario
from pushsim.sim.outputs.summary import build_summary
from pushsim.sim.plants.lip import LipParams, run_lip

pytestmark = pytest.mark.slow  # runs of the two-LIP model and maps: not in the fast tier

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


def test_a_push_above_the_com_of_a_rigid_pendulum_gives_the_closed_form_gain():
    """The closed form behind LipParams.at_body, integrated by MuJoCo: a point mass at
    height h on a massless rod pinned to the floor, pushed for 5 ms at h + arm, leaves
    with the CoM velocity (P / m) (h + arm) / h (the pin's friction adds the rest)."""
    import mujoco

    h, arm, m, impulse, dur = 0.871, 0.289, 85.0, 10.0, 0.005
    model = mujoco.MjModel.from_xml_string(f"""
<mujoco><option timestep="0.0001" gravity="0 0 -9.81"/>
<worldbody><body name="rod"><joint type="hinge" axis="0 1 0"/>
<inertial pos="0 0 {h}" mass="{m}" diaginertia="1e-6 1e-6 1e-6"/></body></worldbody>
</mujoco>""")
    data = mujoco.MjData(model)
    rod = model.body("rod").id
    for _ in range(int(round(dur / model.opt.timestep))):
        mujoco.mj_forward(model, data)
        force = np.array([impulse / dur, 0.0, 0.0])
        mujoco.mj_applyFT(model, data, force, np.zeros(3), np.array([0.0, 0.0, h + arm]),
                          rod, data.qfrc_applied)
        mujoco.mj_step(model, data)
        data.qfrc_applied[:] = 0.0
    v = h * data.qvel[0]  # the CoM's horizontal speed, upright within 0.05 degrees
    gain = LipParams(height=h, at_body=True).push_gain("torso")
    assert gain == pytest.approx((h + arm) / h, abs=2e-3)  # the torso's arm is 0.289 m
    assert v == pytest.approx(impulse / m * (h + arm) / h, rel=2e-3)
    assert LipParams().push_gain("torso") == 1.0  # the paper's model: at the point mass


def test_the_lip_pushed_at_a_bodys_height_is_the_point_mass_pushed_harder():
    """A push P on the torso at its height is, to the bit's noise, a push gain * P on the
    point mass: the same plans, ZMPs and DCMs."""
    sc, t = base_scenario(impulse=20.0, after=1.2)
    gain = LipParams(at_body=True).push_gain("torso")
    push = sc.push[0]
    harder = push.model_copy(update={"impulse": push.impulse * gain})
    a = run_lip(sc, LipParams(at_body=True), shadows=False)
    b = run_lip(sc, LipParams(), pushes=(harder,), shadows=False)
    assert 1.3 < gain < 1.36 and a.fell == b.fell is False
    for name in ("p_mod", "virt", "xi_act", "feet", "delta"):
        np.testing.assert_allclose(getattr(a.trace, name), getattr(b.trace, name), atol=1e-9)
    c = run_lip(sc, LipParams(), shadows=False)  # at the point mass the push asks less
    assert np.abs(c.trace.virt).max() < 0.9 * np.abs(a.trace.virt).max()
