"""The hip strategy (pushsim.stabilizer.hip): the law, the momentum it reads, the IK it drives."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pushsim.sim.robot.estimator import ComEstimator
from pushsim.sim.robot.ik import WholeBodyIK
from pushsim.sim.robot.model import home_data, load_model
from pushsim.stabilizer.hip import Hip, HipParams, to_heading, to_world

pytestmark = pytest.mark.slow  # whole-body runs: not in the fast tier

DT = 0.002


def test_no_excess_leaves_the_trunk_upright_exactly():
    hip = Hip()
    for _ in range(500):
        assert not np.any(hip.update([0.3, -0.9], DT))  # inside the deadband
    assert not hip.active
    assert np.all(hip.stored == 0.0) and np.all(hip.angle == 0.0)


def test_an_excess_is_stored_turns_the_trunk_its_way_and_is_let_go():
    p = HipParams(axes=(True, True))
    hip = Hip(p)
    excess = np.array([3.0, -2.0])  # a push to the right and backward
    peak = np.zeros(2)
    for k in range(int(6.0 / DT)):
        angle = hip.update(excess if k < 25 else np.zeros(2), DT)  # 50 ms of excess
        peak = np.where(np.abs(angle) > np.abs(peak), angle, peak)
        assert np.all(np.abs(angle) <= p.max_angle)
    assert peak[0] > 0.02 and peak[1] < -0.02  # with the excess's signs
    assert np.all(np.abs(hip.angle) < 1e-3) and np.all(np.abs(hip.stored) < 1e-3)  # let go


def test_only_the_axes_asked_for_turn():
    hip = Hip(HipParams(axes=(True, False)))
    for _ in range(100):
        angle = hip.update([3.0, -3.0], DT)
    assert angle[0] > 0.0 and angle[1] == 0.0 and hip.stored[1] == 0.0


def test_at_its_range_the_trunk_stops_and_lets_go():
    p = HipParams(max_angle=0.05)
    hip = Hip(p)
    for _ in range(200):
        angle = hip.update([20.0, 0.0], DT)
    assert angle[0] == pytest.approx(p.max_angle)
    assert hip.stored[0] == 0.0


def test_heading_frame_round_trip():
    v = np.array([0.3, -1.2])
    for yaw in (0.0, 0.7, -2.5):
        np.testing.assert_allclose(to_world(to_heading(v, yaw), yaw), v, atol=1e-15)
    np.testing.assert_allclose(to_heading([1.0, 0.0], np.pi / 2), [0.0, -1.0], atol=1e-15)


def test_measured_angular_momentum_is_mujocos():
    """IMU gyro + encoder differences through Pinocchio = MuJoCo's subtree momentum."""
    model = load_model()
    data = home_data(model)
    rng = np.random.default_rng(1)
    data.qvel[:] = 0.5 * rng.normal(size=model.nv)  # the base's linear velocity included
    mujoco.mj_forward(model, data)
    mujoco.mj_subtreeVel(model, data)
    est = ComEstimator()
    h = 1e-5
    joints = data.qpos[7:].copy()
    est.angular_momentum(data.qpos[3:7], joints - h * data.qvel[6:], data.qvel[3:6], h)
    got = est.angular_momentum(data.qpos[3:7], joints, data.qvel[3:6], h)
    np.testing.assert_allclose(got, data.subtree_angmom[1], atol=1e-8 * np.abs(got).max())


@pytest.mark.parametrize("axis", [0, 1])
def test_the_inertia_is_the_ik_references(axis):
    """HipParams.inertia is the IK reference's angular momentum per unit trunk rate."""
    rate = 0.3

    def momentum(trunk_rate: float) -> np.ndarray:
        ik = WholeBodyIK()
        d = ik.cfg.data
        feet = {s: (d.site_xpos[ik.model.site(f"{s}_sole_site").id].copy(), 0.0, 0.0, 0.0)
                for s in ("left", "right")}
        com = d.subtree_com[1][:2].copy()
        for k in range(60):
            turn = [0.0, 0.0]
            turn[axis] = trunk_rate * k * DT
            ik.solve(com, feet, 0.0, DT, (turn[0], turn[1]))
        return ik.angular_momentum[:2]

    per_rate = (momentum(rate) - momentum(0.0))[axis] / rate
    assert per_rate == pytest.approx(HipParams().inertia[axis], rel=0.1)


def test_only_the_hip_strategy_survives_hip_lateral_stance(tmp_path):
    """The built-in scenario's [expect.ablation]: full falls, hip survives (the paper's
    strategy's run, which falls, is the scenario test's)."""
    import json

    from pushsim.sim.cli import main
    from pushsim.sim.config.resources import builtin_scenarios

    path = builtin_scenarios()["hip_lateral_stance"]
    assert main(["ablate", str(path), "--out", str(tmp_path), "--jobs", "2",
                 "--strategies", "full,hip"]) == 0
    runs = json.loads((tmp_path / "ablation.json").read_text())["runs"]
    assert {r["strategy"]: r["survived"] for r in runs} == {"full": False, "hip": True}


def test_unpushed_the_hip_strategy_is_full_bit_for_bit():
    """Walking at 0.3 m/s unpushed, the measured excess stays inside the deadband (touch-downs
    included): the trunk never turns and the run is the paper's strategy's, bit for bit."""
    from pushsim.sim.config.resources import builtin_scenarios
    from pushsim.sim.config.scenario import load_scenario
    from pushsim.sim.plants.wholebody import run_mujoco

    sc = load_scenario(builtin_scenarios()["walk_forward"])
    sc = sc.replace(duration=4.5, gait=sc.gait.model_copy(update={"steps": 4}))
    full, hip = (run_mujoco(sc, shadows=False, strategy=s) for s in ("full", "hip"))
    assert full.steps_taken >= 4 and not hip.fell
    for a, b in ((full.trace.xi_act, hip.trace.xi_act), (full.trace.p_ref, hip.trace.p_ref),
                 (full.wholebody.com, hip.wholebody.com)):
        assert np.array_equal(a, b)


def test_a_hip_run_says_how_far_the_trunk_turned(tmp_path):
    """summary.json's ``hip`` and run.rrd's trunk plot, for a run that turns it."""
    import pushsim

    result = pushsim.run("hip_lateral_stance", strategy="hip", out=tmp_path)
    assert not result["fell"]
    hip = result["hip"]
    assert 0.5 < hip["max_roll_deg"] <= np.degrees(HipParams().max_angle) + 1e-9
    assert hip["max_pitch_deg"] == 0.0  # roll only by default
    assert hip["turned_s"] > 0.2
    assert (tmp_path / "run.rrd").stat().st_size > 0
