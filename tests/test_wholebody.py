"""The whole-body loop: sensors, estimator, IK, swing, walking in place."""

from __future__ import annotations

import json
import math
import pickle
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from pushsim.sim.cli import main
from pushsim.sim.config.controller import WholeBodyParams
from pushsim.sim.config.resources import SCENARIO_DIR
from pushsim.sim.config.scenario import Push, load_scenario
from pushsim.sim.outputs.summary import build_summary
from pushsim.sim.plants.wholebody import run_mujoco
from pushsim.sim.robot.estimator import ComEstimator
from pushsim.sim.robot.ik import WholeBodyIK
from pushsim.sim.robot.model import home_data, load_model
from pushsim.sim.robot.sensors import SensorMap
from pushsim.sim.robot.swing import Swing, quintic_step

pytestmark = pytest.mark.slow  # whole-body runs: not in the fast tier


def _settled():
    model = load_model()
    data = home_data(model)
    data.ctrl[:] = data.qpos[7:]
    for _ in range(1000):
        mujoco.mj_step(model, data)
    return model, data


def _contact_cop(model, data) -> np.ndarray:
    """ZMP from MuJoCo's own contact forces (the truth the F/T reading must match)."""
    floor = model.geom("floor").id
    total, moment = 0.0, np.zeros(2)
    f6 = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if floor not in (c.geom1, c.geom2):
            continue
        mujoco.mj_contactForce(model, data, i, f6)
        fz = (c.frame.reshape(3, 3).T @ f6[:3])[2]
        total += fz
        moment += fz * c.pos[:2]
    return moment / total


def _soles(model, data) -> list[np.ndarray]:
    """Where the soles stand (the footholds a controller would hold)."""
    return [data.site_xpos[model.site(f"{s}_sole_site").id][:2].copy() for s in ("left", "right")]


def test_ft_sensors_give_the_contact_zmp():
    model, data = _settled()
    r = SensorMap(model).read(data.sensordata, ComEstimator(), _soles(model, data))
    assert r.left.loaded and r.right.loaded
    np.testing.assert_allclose(r.zmp, _contact_cop(model, data), atol=3e-3)
    weight = float(np.sum(model.body_mass)) * 9.81
    assert r.left.force_z + r.right.force_z == pytest.approx(weight, rel=0.05)


def test_estimator_finds_the_true_com_from_imu_and_encoders():
    model, data = _settled()
    est = ComEstimator()
    holds = _soles(model, data)
    r = SensorMap(model).read(data.sensordata, est, holds)
    x, _ = est.update(r.quat, r.q, holds, [0.5, 0.5], 0.002)
    np.testing.assert_allclose(x, data.subtree_com[1][:2], atol=1e-6)


def test_ik_reaches_its_targets():
    ik = WholeBodyIK()
    feet = {"left": (np.array([0.05, 0.09, 0.02]), 0.1, 0.0, 0.0),
            "right": (np.array([0.0, -0.09, 0.0]), 0.0, 0.0, 0.02)}
    for _ in range(300):
        ik.solve(np.array([0.01, -0.03]), feet, 0.05)
    np.testing.assert_allclose(ik.com_position()[:2], [0.01, -0.03], atol=1e-3)
    site = ik.cfg.data.site_xpos[ik.model.site("left_sole_site").id]
    np.testing.assert_allclose(site, [0.05, 0.09, 0.02], atol=1e-3)


def test_swing_lands_at_rest_on_a_moving_target():
    sw = Swing(np.zeros(3), 0.0, 0.5)
    dt, z_max = 0.002, 0.0
    target = np.array([0.2, 0.0, 0.0])
    for k in range(250):
        if k == 100:
            target = np.array([0.35, 0.05, 0.1])  # a footstep change mid-swing
        p, z = sw.step(k * dt, target, dt)
        z_max = max(z_max, z)
    np.testing.assert_allclose(p, target, atol=1e-9)
    assert np.all(sw.v == 0.0) and z == pytest.approx(0.0, abs=1e-9) and z_max > 0.05
    pos, vel, acc = quintic_step(np.zeros(1), np.ones(1), np.zeros(1), np.ones(1), 1.0, 1e-6)
    assert vel[0] == pytest.approx(1.0, abs=1e-4)  # starts from the current velocity


def test_the_swing_step_on_floats_is_the_array_formula_to_the_bit():
    """quintic_step works axis by axis in floats: the quintic's formula on the arrays
    gives the same bits."""
    from pushsim.planner.reach import _quintic

    rng = np.random.default_rng(1)
    for _ in range(2000):
        p, v, a, goal = (rng.normal(size=3) for _ in range(4))
        remaining, dt = float(rng.uniform(0.003, 0.6)), 0.002
        c0, c1, c2, c3, c4, c5 = _quintic(p, v, a, goal, remaining)
        s = dt
        want = (c0 + c1 * s + c2 * s**2 + c3 * s**3 + c4 * s**4 + c5 * s**5,
                c1 + 2 * c2 * s + 3 * c3 * s**2 + 4 * c4 * s**3 + 5 * c5 * s**4,
                2 * c2 + 6 * c3 * s + 12 * c4 * s**2 + 20 * c5 * s**3)
        got = quintic_step(p, v, a, goal, remaining, dt)
        assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))


def test_ik_poses_are_minks_to_the_bit():
    """The IK's targets, MuJoCo's quaternion operations in Python floats, are mink's
    SO3.from_rpy_radians poses, bit for bit (zero and tiny angles, zeros' signs included)."""
    import mink

    from pushsim.sim.robot.ik import _se3

    rng = np.random.default_rng(2)
    for k in range(2000):
        roll, pitch, yaw = rng.uniform(-3.2, 3.2, 3) * (rng.random(3) > 0.3)
        if k % 5 == 0:
            roll = 1e-17
        pos = rng.normal(size=3)
        want = mink.SE3.from_rotation_and_translation(
            mink.SO3.from_rpy_radians(roll, pitch, yaw), pos)
        got = _se3(pos, yaw, roll, pitch).wxyz_xyz
        assert np.array_equal(got, want.wxyz_xyz)
        assert np.array_equal(np.signbit(got), np.signbit(want.wxyz_xyz))  # zeros too


@pytest.mark.parametrize("knees_apart", [False, True])
def test_the_lean_ik_qp_is_minks(knees_apart):
    """The IK's own QP path gives mink's objective to the bit and mink.solve_ik's step
    within 1e-9, joint and speed limits active, over random reachable configurations."""
    import mink

    from pushsim.sim.robot.ik import IK_DAMPING, _se3

    ik = WholeBodyIK(knees_apart=knees_apart)
    rng = np.random.default_rng(3)
    lim = ik.model.jnt_range[1:]
    home = ik.cfg.q.copy()
    bound = 0
    for _ in range(150):
        q = home.copy()
        q[:3] += rng.normal(scale=0.05, size=3)
        q[7:] = np.clip(q[7:] + rng.normal(scale=0.3, size=q.size - 7), lim[:, 0] + 1e-4,
                        lim[:, 1] - 1e-4)
        ik.cfg.update(q)
        for side in ("left", "right"):
            pos = ik.cfg.data.site_xpos[ik._sites[side]] + rng.normal(scale=0.05, size=3)
            ik.feet[side].set_target(_se3(pos, *rng.normal(scale=[0.3, 0.1, 0.1])))
        ik.com.set_target(ik.cfg.data.subtree_com[1] + rng.normal(scale=0.05, size=3))
        upright = _se3(np.zeros(3), rng.normal(scale=0.3))
        ik.pelvis.set_target(upright)
        ik.torso.set_target(upright)
        dt = 0.002 * (1.0 + 20.0 * rng.random())
        prob = mink.build_ik(ik.cfg, ik.tasks, dt, IK_DAMPING, ik.limits)
        H, c = ik._objective()
        assert np.array_equal(H, prob.P) and np.array_equal(c, prob.q)
        step = dt * ik._solve_ik(dt)
        want = dt * mink.solve_ik(ik.cfg, ik.tasks, dt, "daqp", damping=IK_DAMPING,
                                  limits=ik.limits)
        np.testing.assert_allclose(step, want, rtol=0.0, atol=1e-9)
        lo, hi = ik._bounds(dt)
        bound += int(np.sum(np.isclose(step, lo, atol=1e-12) | np.isclose(step, hi, atol=1e-12)))
    assert bound > 100  # the limits were active, not only stated


MUJOCO_SCENARIOS = [p for p in sorted((SCENARIO_DIR).glob("*.toml"))
                    if load_scenario(p).model == "mujoco"]
SHARED = ("walk_forward", "walk_in_place")  # read by other tests too: one run (conftest)


@pytest.mark.parametrize("path", [
    pytest.param(p, id=p.stem, marks=[pytest.mark.shared_run(p.stem)] if p.stem in SHARED
                 else []) for p in MUJOCO_SCENARIOS])
def test_mujoco_scenario_expectations_hold(path, tmp_path, request):
    """Every whole-body scenario runs as a test through its [expect] table, writing a run.rrd
    that Rerun verifies and that holds the entities the architecture page lists. The
    scenarios other tests read too run once, through the API (``pushsim run`` is the
    API's call); the rest through the CLI."""
    if request.node.get_closest_marker("shared_run") is not None:
        tmp_path = request.getfixturevalue("shared_run")(path.stem).out
    else:
        assert main(["run", str(path), "--out", str(tmp_path)]) == 0
    text = (tmp_path / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text  # a fall is a verdict, not a crash
    s = json.loads(text)
    assert s["model"] == "mujoco" and s["expectations"]["held"]
    if s["fell"]:
        assert s["fall_reason"] and s["fall_time"] > 0.0
    assert s["planner"]["kept_previous"] == 0 and s["planner"]["process_faults"] == 0
    if s["steps_taken"] and not s["pushes"]:
        assert s["landing_error_m"]["max"] < 0.01  # no push: feet land within 1 cm of plan
    rrd = tmp_path / "run.rrd"
    rerun = str(Path(sys.executable).parent / "rerun")
    assert subprocess.run([rerun, "rrd", "verify", str(rrd)], check=False,
                          capture_output=True).returncode == 0
    stats = subprocess.run([rerun, "rrd", "stats", str(rrd)], check=False, capture_output=True,
                           text=True).stdout
    for entity in ("/robot/pelvis", "/robot/left_foot", "/world/push", "/world/zmp/reference",
                   "/world/zmp/measured", "/world/dcm", "/world/dcm/stem", "/world/com",
                   "/world/footsteps/modified",
                   "/world/footsteps/nominal", "/world/support",
                   "/plots/force/x", "/plots/inclination_error/y", "/plots/virtual_zmp/x",
                   "/plots/zmp_x/modified", "/plots/footstep_change/x", "/plots/foot_x/left",
                   "/plots/qp/solve_ms", "/plots/qp/status"):
        assert entity in stats, entity
    if s["pushes"]:  # every push's unpushed shadow, one series broken between them
        assert "/plots/zmp_x/unpushed" in stats


def test_lockstep_runs_are_bit_identical():
    """Two runs with a push agree bit for bit, shadows included; and a shadow is the run
    itself until the push has reached a plan (one 10 ms re-plan period)."""
    sc = load_scenario(SCENARIO_DIR / "walk_in_place.toml")
    sc = sc.model_copy(update={"duration": 3.0, "push": (Push(t=1.25, impulse=10.0),)})
    a, b = run_mujoco(sc), run_mujoco(sc)
    ea, eb = a.wholebody, b.wholebody
    s_t, s_ref, _ = a.trace.shadows[0]
    np.testing.assert_array_equal(s_ref, b.trace.shadows[0][1])
    k = int(np.searchsorted(a.trace.t, s_t[0] - 1e-9))
    np.testing.assert_array_equal(s_ref[:5], a.trace.p_ref[k:k + 5])  # the first 10 ms
    assert np.abs(s_ref - a.trace.p_ref[k:k + len(s_t)]).max() > 1e-5  # then the push shows
    for name in ("p_ref", "p_mod", "virt", "feet", "xi_act"):
        np.testing.assert_array_equal(getattr(a.trace, name), getattr(b.trace, name))
    np.testing.assert_array_equal(ea.com, eb.com)
    assert math.isfinite(float(ea.com[-1, 2]))
    sa, sb = (build_summary(sc, "mujoco", r, 1.0) for r in (a, b))
    for s in (sa, sb):  # wall-clock fields are the only ones allowed to differ
        for key in ("qp_solve_ms", "cycle_ms"):
            s["planner"].pop(key)
        s.pop("control_tick_ms")
    assert sa == sb and sa["landing_error_m"]["max"] is not None


@pytest.mark.parametrize("beside", [True, False])
def test_shadows_beside_the_run_are_the_ones_run_in_turn(monkeypatch, beside):
    """A push's shadow run in a forked process (ShadowJob) is the one run in turn, bit for
    bit, and so is the run; two shadows at once included (pushes 0.15 s apart)."""
    import pushsim.sim.plants.wholebody as wb

    sc = load_scenario(SCENARIO_DIR / "walk_in_place.toml")
    sc = sc.model_copy(update={"duration": 2.5, "push": (Push(t=1.25, impulse=10.0),
                                                         Push(t=1.4, impulse=8.0))})
    monkeypatch.setattr(wb, "parallel_shadows", lambda mode: beside)
    a = run_mujoco(sc)
    monkeypatch.setattr(wb, "parallel_shadows", lambda mode: not beside)
    b = run_mujoco(sc)
    assert list(a.trace.shadows) == list(b.trace.shadows) == [0, 1]
    for i in (0, 1):
        (ta, ra, pa), (tb, rb, pb) = a.trace.shadows[i], b.trace.shadows[i]
        np.testing.assert_array_equal(ta, tb)
        np.testing.assert_array_equal(ra, rb)
        assert len(pa) == len(pb) > 50
        assert pickle.dumps(list(pa)) == pickle.dumps(list(pb))  # every plan, to the bit
    for name in ("p_ref", "p_mod", "xi_act"):
        np.testing.assert_array_equal(getattr(a.trace, name), getattr(b.trace, name))


def test_a_shadow_that_fails_beside_the_run_says_why(monkeypatch):
    import pushsim.sim.plants.wholebody as wb

    def broken(*args):
        raise ValueError("the shadow's own error")

    monkeypatch.setattr(wb, "parallel_shadows", lambda mode: True)
    monkeypatch.setattr(wb, "_continue", broken)  # the forked child runs this module's code
    sc = load_scenario(SCENARIO_DIR / "walk_in_place.toml")
    sc = sc.model_copy(update={"duration": 1.5, "push": (Push(t=1.0, impulse=5.0),)})
    with pytest.raises(RuntimeError, match="(?s)shadow run failed.*the shadow's own error"):
        run_mujoco(sc)


def test_killing_the_planner_process_does_not_stop_the_run():
    sc = load_scenario(SCENARIO_DIR / "walk_in_place.toml")
    sc = sc.model_copy(update={"duration": 3.0})
    run = run_mujoco(sc, fault_at=1.5)
    extra = run.wholebody
    assert extra.planner_faults == 1 and extra.planner_restarts == 1
    assert not run.fell and run.trace.t[-1] > 2.99  # it walked on, to the end
    assert any(t > 1.6 for t, _ in run.trace.plans)  # and re-planned after the restart


def test_a_negligible_push_is_no_response_on_the_robot():
    """The shadow copies the whole run, so everyday model errors are not read as a response."""
    sc = load_scenario(SCENARIO_DIR / "walk_in_place.toml")
    sc = sc.model_copy(update={"duration": 6.0, "push": (Push(t=4.25, impulse=0.01),)})
    run = run_mujoco(sc)
    entry = build_summary(sc, "mujoco", run, 1.0)["pushes"][0]
    assert entry["response"] == "none" and entry["max_zmp_reference_shift"] < 1e-3


def test_weight_transfers_follow_the_modified_zmp_sideways():
    """Walking on the spot, the measured ZMP keeps up with the modified one through the
    weight transfers (double support), so the lateral modified ZMP does not saturate (no
    virtual ZMP). Measured with the load split before the exact one (below): the lateral
    gap between the measured and the modified ZMP in
    double support has a median of 1.5 mm with the foot force difference control and
    20.6 mm without. With the stabilizer's 5 mm sole margin neither saturates; with the
    1 cm margin before it, the lateral modified ZMP without the control saturated 2.2 %
    of the time (virtual ZMP up to 0.5 mm), so what the control fixes is now asserted as
    the gap alone. Before the angular momentum terms the gap was 3.4 against 21.5 mm and
    without the control it saturated 45 % of the time (up to 4.6 mm; 32 %, up to 44 mm,
    with the fixed 8 /s pole and without swing-foot levelling): the desired model's CoM
    now needs less of the ZMP's lateral travel. Since the load split and the feet's CoP
    targets realize the modified ZMP exactly (pushsim.stabilizer.distribution), the
    median gap is 4.1 mm with the control and 22.3 mm without (5.5 times): the law before
    also shifted both CoPs sideways by the stabilizer's lateral correction on top of the
    split, asking more than the modified ZMP, which hid part of the lag (1.5 against
    20.6 mm then)."""
    from pushsim.sim.config.gait import timing_of

    sc = load_scenario(SCENARIO_DIR / "walk_in_place.toml")
    sc = sc.model_copy(update={"duration": 6.0})
    timing = timing_of(sc)

    def lateral(params: WholeBodyParams) -> tuple[bool, np.ndarray, float]:
        run = run_mujoco(sc, shadows=False, params=params)
        tr, after = run.trace, run.trace.t > 2.0
        ds = after & np.array([timing.phase_at(t).kind == "ds" for t in tr.t])
        gap = np.abs(run.wholebody.p_meas[ds, 1] - tr.p_mod[ds, 1])
        return run.fell, np.abs(tr.virt[after, 1]), float(np.nanmedian(gap))

    fell, virt, gap = lateral(WholeBodyParams())
    assert not fell and virt.max() < 1e-4 and gap < 0.005
    off_fell, _, off_gap = lateral(WholeBodyParams(force_damping=None))
    assert not off_fell and off_gap > 0.015 and off_gap > 4.0 * gap  # what it fixes


def test_the_stabilizer_pole_hands_a_push_over_before_the_landing():
    """The scheduled second pole (WholeBodyParams.alpha None): omega while the next
    touch-down is more than 1/omega away, rising to alpha_max as it nears, and the
    planner's virtual-ZMP prediction (38) uses the same rate."""
    from pushsim.sim.plants.wholebody import CONTROL_EVERY, physics
    from pushsim.sim.robot.controller import Controller

    model = load_model()
    data = home_data(model)
    params = WholeBodyParams()
    ctl = Controller(model, data, load_scenario("walk_in_place"), params, "inprocess",
                     True, True)
    dt = CONTROL_EVERY * model.opt.timestep
    seen = []
    for k in range(int(round(2.5 / dt))):
        t = k * dt
        ctl.step(t, data, dt)
        physics(model, data, (), [])
        assert ctl.walker.virt_rate == ctl.gains.alpha
        seen.append((ctl.walker.phase, t, ctl.gains.alpha))
    ss = [(ph, t, a) for ph, t, a in seen if ph.kind == "ss"]
    assert ss, "the run must reach single support"
    for ph, t, a in seen:
        left = ph.t1 - t if ph.kind == "ss" else math.inf if ph.kind == "stand" else \
            ph.t1 - t + ctl.timing.single_support_time
        if left > 1.0 / ctl.omega:
            assert a == pytest.approx(ctl.omega)
        else:
            assert ctl.omega < a <= params.alpha_max
    late = [a for ph, t, a in ss if ph.step == ss[0][0].step]
    assert late[-1] == params.alpha_max and all(np.diff(late) >= 0)


@pytest.mark.shared_run("walk_forward")
def test_walking_forward_keeps_the_modified_zmp_off_its_limit_in_single_support(shared_run):
    """Walking at 0.3 m/s unpushed, the modified ZMP stays at least 10 mm inside the
    stabilizer's sole in single support and the true CoM within 6 mm of the desired
    model's, so a push meets a stabilizer with room. Measured over 17 steps: at least
    19.3 mm, and 3.3 mm at most (mean 1.5); with the soles' point contacts of the model
    before 0.3.0 19.7 and 2.2 mm (mean 1.6); before the double support's exact load split
    and ground seeking 20.4 and 3.7 mm (mean 3.0); with the 1 cm sole margin before the
    5 mm, 15.4 and 3.4 mm (mean 2.4). Without the angular momentum terms
    (``WholeBodyParams.momentum`` 0) 4.0 mm and 16.4 mm (mean 8.8); with the fixed 8 /s
    pole as well the modified ZMP reached the limit."""
    from pushsim.planner.gait import LEFT
    from pushsim.planner.support import Foot, Sole, region
    from pushsim.sim.config.gait import timing_of

    result = shared_run("walk_forward")  # no push: the same run as run_mujoco(..., shadows=False)
    sc, run = result.scenario, result.run_result
    assert not run.fell
    timing, sole = timing_of(sc), Sole(margin=WholeBodyParams().stab_margin)
    margins, errors = [], []
    for k, t in enumerate(run.trace.t):
        ph = timing.phase_at(t)
        if t < 4.0 or ph.kind != "ss" or ph.step >= timing.steps:
            continue
        x, y = run.trace.feet[k, 0 if ph.stance == LEFT else 1]
        hp = region((Foot(float(x), float(y), 0.0),), sole)  # walking straight: yaw 0
        margins.append(float(np.min(hp.d - hp.A @ run.trace.p_mod[k])))
        errors.append(np.linalg.norm(run.wholebody.com[k, :2] - run.wholebody.com_des[k]))
    assert len(margins) > 3000
    assert min(margins) > 0.010
    assert max(errors) < 0.006


def test_the_angular_momentum_term_is_the_robots_own_cop_dynamics():
    """The CoM acceleration :func:`momentum_accel` adds to the LIP is MuJoCo's: with both
    arms swinging (pitch and roll, 1.5 Hz) on a standing robot, ``c'' = (g + z'')/z (c -
    p) + momentum_accel(dL/dt)`` from the true CoM, contact ZMP and centroidal angular
    momentum, to 2 % of the term in x and 11 % in y (measured: 0.006 and 0.035 m/s² of
    0.44 and 0.33). Without the term, or with its sign flipped, the misfit is its size."""
    from pushsim.stabilizer.laws import momentum_accel

    model, data = _settled()
    home = data.qpos[7:].copy()
    act = {model.joint(model.actuator(i).trnid[0]).name: i for i in range(model.nu)}
    dt, mass = model.opt.timestep, float(model.body_subtreemass[1])
    com, vel, ang, zmp = [], [], [], []
    for k in range(1500):
        w = 2 * math.pi * 1.5 * k * dt
        data.ctrl[:] = home
        for side in ("left", "right"):
            data.ctrl[act[f"{side}_shoulder_pitch"]] += 0.6 * math.sin(w)
            data.ctrl[act[f"{side}_shoulder_roll"]] += 0.4 * math.cos(w)
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        com.append(data.subtree_com[1].copy())
        vel.append(data.subtree_linvel[1].copy())
        ang.append(data.subtree_angmom[1].copy())
        zmp.append(_contact_cop(model, data))
        mujoco.mj_step(model, data)
    com, vel, ang, zmp = (np.array(a)[200:] for a in (com, vel, ang, zmp))
    acc = (vel[2:] - vel[:-2]) / (2 * dt)  # central differences at the middle samples
    rate = (ang[2:] - ang[:-2]) / (2 * dt)
    com, zmp = com[1:-1], zmp[1:-1]
    lip = ((9.81 + acc[:, 2]) / com[:, 2])[:, None] * (com[:, :2] - zmp)
    term = np.array([momentum_accel(r[:2], mass, z) for r, z in zip(rate, com[:, 2],
                                                                     strict=True)])

    def rms(a):
        return np.sqrt(np.mean(a**2, axis=0))

    size = rms(term)
    assert np.all(size > 0.2)  # the arms' swing moves the CoM measurably
    assert np.all(rms(acc[:, :2] - lip - term) < 0.15 * size)
    assert np.all(rms(acc[:, :2] - lip) > 0.8 * size)
    assert np.all(rms(acc[:, :2] - lip + term) > 1.5 * size)


def test_the_push_momentum_term_acts_on_a_torso_push_only():
    """``WholeBodyParams.push_momentum``: unpushed, walking at 0.3 m/s, the measured excess
    angular momentum stays inside ``push_deadband`` (lift-offs and touch-downs included)
    and the run is the one without the term, bit for bit; a 20 N·s torso push at the start
    of single support gives the robot more than that, and the run differs."""
    sc = load_scenario(SCENARIO_DIR / "walk_forward.toml")
    sc = sc.replace(duration=4.5, gait=sc.gait.model_copy(update={"steps": 4}))
    on, off = WholeBodyParams(), WholeBodyParams(push_momentum=0.0)
    assert on.push_momentum == 1.0
    a, b = (run_mujoco(sc, shadows=False, params=p) for p in (on, off))
    assert a.steps_taken >= 4 and not a.fell
    for x, y in ((a.trace.xi_act, b.trace.xi_act), (a.trace.p_ref, b.trace.p_ref),
                 (a.wholebody.com, b.wholebody.com)):
        assert np.array_equal(x, y)
    pushed = sc.model_copy(update={"push": (Push(t=2.75, impulse=20.0),)})
    a, b = (run_mujoco(pushed, shadows=False, params=p) for p in (on, off))
    assert not a.fell and not b.fell
    assert not np.array_equal(a.trace.p_ref, b.trace.p_ref)


def test_the_ik_keeps_the_references_yaw_momentum_small_when_asked():
    """``WholeBodyIK(yaw_momentum=...)``: a swing foot sent 0.25 m back and out in 0.2 s (a
    landing moved by a push) gives the reference a yaw momentum about its CoM the stance
    foot would have to hold; with the row the upper body turns against it and the
    reference's |L_z| stays a fraction of it, while the feet still reach their targets."""
    def swing(cost: float) -> tuple[float, float]:
        ik = WholeBodyIK(yaw_momentum=cost)
        stance = (np.array([0.0, -0.09, 0.0]), 0.0, 0.0, 0.0)
        start, end = np.array([0.0, 0.09, 0.05]), np.array([-0.15, 0.29, 0.05])
        for _ in range(200):  # settle on one foot, the other lifted
            ik.solve(np.array([0.0, -0.05]), {"left": (start, 0.0, 0.0, 0.0), "right": stance},
                     0.0)
        peak = 0.0
        for k in range(100):  # 0.2 s, smoothstep
            s = (k + 1) / 100
            pos = start + (end - start) * (3 * s**2 - 2 * s**3)
            ik.solve(np.array([0.0, -0.05]), {"left": (pos, 0.0, 0.0, 0.0), "right": stance},
                     0.0)
            peak = max(peak, abs(float(ik.angular_momentum[2])))
        site = ik.cfg.data.site_xpos[ik.model.site("left_sole_site").id]
        return peak, float(np.linalg.norm(site - end))

    free, free_miss = swing(0.0)
    held, held_miss = swing(WholeBodyParams().yaw_momentum)
    assert free > 1.0  # N·m·s: what the leg's swing gives the reference
    assert held < 0.3 * free  # measured: 2.39 -> 0.54 N·m·s at the controller's 3
    assert free_miss < 5e-3 and held_miss < 5e-3
    with pytest.raises(ValueError, match="yaw_momentum"):  # not silently dropped
        WholeBodyIK(solver="osqp", yaw_momentum=1.0)


def test_a_held_com_height_lets_a_swing_too_fast_for_the_leg_lag_instead_of_lifting_the_body():
    """``WholeBodyIK(com_height_cost=...)``: the rear sole, its leg near straight, sent
    0.6 m forward and 6 cm up in 0.2 s (a re-timed swing after a forward push) is faster
    than the leg's joints (8 rad/s). At the paper stack's cost of 20 the IK lifts the
    whole body to follow it (the CoM leaves its height); at all's 1000 the height holds
    and the sole lags its target instead."""
    from pushsim.sim.config.strategy import HELD_HEIGHT_COST

    def swing(cost: float) -> tuple[float, float]:
        ik = WholeBodyIK(com_height_cost=cost)
        stance = (np.array([0.0, 0.09, 0.0]), 0.0, 0.0, 0.0)
        start, end = np.array([-0.28, -0.09, 0.0]), np.array([0.32, -0.09, 0.06])
        for _ in range(300):  # settle with the rear foot far behind
            ik.solve(np.array([0.0, 0.05]), {"left": stance, "right": (start, 0.0, 0.0, 0.0)},
                     0.0)
        z0, rise, lag = ik.com_position()[2], 0.0, 0.0
        for k in range(100):  # 0.2 s, a quintic from rest to rest
            s = (k + 1) / 100
            pos = start + (end - start) * (10 * s**3 - 15 * s**4 + 6 * s**5)
            ik.solve(np.array([0.0, 0.05]), {"left": stance, "right": (pos, 0.0, 0.0, 0.0)},
                     0.0)
            rise = max(rise, ik.com_position()[2] - z0)
            site = ik.cfg.data.site_xpos[ik.model.site("right_sole_site").id]
            lag = max(lag, float(np.linalg.norm(site - pos)))
        return rise, lag

    free_rise, free_lag = swing(WholeBodyParams().com_height_cost)
    held_rise, held_lag = swing(HELD_HEIGHT_COST)
    assert free_rise > 0.02  # m: the body lifted after the sole (measured 34 mm -> 0.2 mm,
    # the sole's lag 0.2 -> 5 mm)
    assert held_rise < 0.3 * free_rise
    assert held_lag > free_lag  # the sole lags instead
