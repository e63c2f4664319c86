"""A fall explains itself: the fall analysis names the right first cause on constructed
cases, and unpushed walking shows none of its causes."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

import pushsim
from pushsim.sim.config.controller import WholeBodyParams
from pushsim.sim.config.scenario import Command, load_scenario
from pushsim.sim.experiments import pushmap
from pushsim.sim.experiments.probe import PUSH_DURATION
from pushsim.sim.outputs.fall import CAUSES, analyse, events, why_lines
from pushsim.sim.plants import wholebody
from pushsim.sim.plants.wholebody import run_mujoco
from pushsim.sim.robot.model import home_data, load_model
from pushsim.sim.robot.realism import plant_model
from pushsim.sim.robot.swing import SwingLimits, quintic_demand

pytestmark = pytest.mark.slow  # whole-body runs: not in the fast tier


def _short(name: str, duration: float, steps: int, **gait):
    sc = load_scenario(name)
    return sc.replace(duration=duration, push=[], expect={},
                      gait=sc.gait.model_dump() | {"steps": steps} | gait)


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.shared_run(n))
                                  for n in ("walk_in_place", "walk_forward")])
def test_unpushed_walking_shows_no_cause(name, shared_run):
    """The thresholds sit above what walking itself does: no cause in the scenario's 44
    steps on the spot, or its 20 at 0.3 m/s (the worker's one run of it, conftest)."""
    run = shared_run(name)
    sc, result = run.scenario, run.run_result
    assert not result.fell and not sc.push
    assert events(result, sc, 0.0, sc.duration) == []
    assert analyse(result, sc) is None


def test_a_push_far_beyond_capability_saturates_first(tmp_path):
    """60 N*s forward at the start of single support: the modified ZMP saturates at once,
    the DCM leaves the capture region before the fall; summary.json and run.rrd say so."""
    summary = pushsim.run("push_beyond_capability", out=tmp_path)
    fa = summary["fall_analysis"]
    assert summary["fell"] and fa["first"] == "zmp_saturated"
    assert fa["window"][0] == pytest.approx(summary["pushes"][0]["t"])
    causes = [e["cause"] for e in fa["events"]]
    assert "dcm_outside_capture_region" in causes and set(causes) <= set(CAUSES)
    times = [e["t"] for e in fa["events"]]
    assert times == sorted(times) and times[-1] <= summary["fall_time"]
    assert json.loads((tmp_path / "summary.json").read_text())["fall_analysis"] == fa
    assert b"fall/why" in (tmp_path / "run.rrd").read_bytes()
    lines = why_lines(fa)
    assert lines[0].startswith("why it fell") and "fell:" in lines[-1]


def test_an_impossible_step_is_named_first():
    """Steps of 0.25 s (0.15 s single support) at 1.6 m/s: the first swing must carry the
    foot 0.4 m in 0.135 s, 127 m/s² at its peak, more than the leg's 87 m/s².

    Constructed without the angular momentum terms (``momentum`` 0): with them the
    controller starts this 1.6 m/s gait with the ZMP at the heels' edge in the first
    double support (the legs' momentum as the pelvis speeds up over them asks for it),
    which is then, rightly, the first cause named."""
    # a gait the scenario bounds refuse (steps under 0.3 s, landings 0.42 m away: config/bounds.py),
    # which is what this case needs: built past the validation, on purpose
    sc = _short("walk_forward", 4.0, 4)
    sc = sc.model_copy(update={"gait": sc.gait.model_copy(update={
        "steps": 10, "step_time": 0.25, "double_support_time": 0.1,
        "commands": (Command(t=0.0, vx=1.6),)})})
    result = run_mujoco(sc, shadows=False, params=WholeBodyParams(momentum=0.0))
    fa = analyse(result, sc)
    assert result.fell and fa["first"] == "landing_unreachable"
    assert fa["events"][0]["t"] == pytest.approx(sc.gait.start + sc.gait.double_support_time,
                                                 abs=0.02)


def test_with_the_stabilizer_off_the_robot_leaves_its_plan_first():
    """20 N*s (survived with the stabilizer) with (36)-(37) switched off: nothing brings
    the DCM back to the desired model's, and that is the first cause named.

    Constructed without the angular momentum terms (``momentum`` 0): with them and no
    stabilizer the robot does not walk even unpushed (its DCM is 50 mm from the desired
    model's at 2.5 s, and a stance sole rolls onto its edge at 4.24 s, just before this
    push), so the push's case is not what the analysis would be shown."""
    sc = _short("walk_in_place", 8.0, 8).with_push(t=4.25, impulse=20.0, duration=0.05)
    result = run_mujoco(sc, shadows=False, stabilizer_on=False,
                        params=WholeBodyParams(momentum=0.0))
    fa = analyse(result, sc)
    assert result.fell and fa["first"] == "dcm_error"
    assert "zmp_saturated" not in [e["cause"] for e in fa["events"]]  # no stabilizer, no edge


def test_a_swing_foot_lifted_under_load_is_named():
    """Walking at 0.3 m/s, 50 N*s backward in double support (the map's cell: the LIP
    survives 70 N*s there, the robot 47.8 with the planner's full-sole fallback, when
    this case went from 47 to 50 N*s; 45 before it, 26 before the soles' torsional
    friction, when this case was 28 N*s): the push loads the rear foot, which the gait
    clock lifts 0.125 s later carrying 82 % of the weight, and the robot drops onto its
    front foot.
    That is named, after the saturation and before the DCM leaves the capture region.
    Unpushed walking never lifts a foot past the threshold (the test above; measured at
    most 5.6 % of the weight)."""
    sc = load_scenario("walk_forward")
    k = pushmap.push_step(sc)
    t = pushmap.phase_time(sc, k, "ds")
    sc = pushmap.probe_scenario(sc).with_push(
        t=t, impulse=50.0, duration=PUSH_DURATION, direction=[-1.0, 0.0, 0.0])
    result = run_mujoco(sc, shadows=False)
    fa = analyse(result, sc)
    assert result.fell
    causes = [e["cause"] for e in fa["events"]]
    lifted = fa["events"][causes.index("foot_lifted_loaded")]
    assert lifted["t"] == pytest.approx(t + 0.125, abs=0.01) and "left foot" in lifted["detail"]
    assert causes.index("zmp_saturated") < causes.index("foot_lifted_loaded") < \
        causes.index("dcm_outside_capture_region")


def _on_the_spot_diagonal_push(k: int = 6, impulse: float = 24.0):
    """Walking on the spot, a push backward toward the swing side (135 deg) on the torso in
    the middle of single support of step ``k``."""
    sc = load_scenario("walk_in_place")
    t = pushmap.phase_time(sc, k, "ss_mid")
    sc = sc.replace(duration=t + 3.0, push=[], expect={},
                    gait=sc.gait.model_dump() | {"steps": k + 4})
    return sc.with_push(t=t, impulse=impulse, duration=PUSH_DURATION,
                        direction=[-np.sqrt(0.5), np.sqrt(0.5), 0.0]), t


def test_a_stance_foot_spinning_is_named(monkeypatch):
    """Soles of point contacts without torsional friction (condim 3, the model before 0.3.0):
    24 N*s at 135 deg in the middle of single support turns the stance sole about the
    vertical on its heel corner, 3 deg within 0.16 s, while the swing leg reaches back;
    that is named before the landing the swing can no longer make and before the sole
    slides. With the model's torsional friction the same push is survived (the map's cell
    went 22.4 -> 45+ N*s with it; the lab notebook). Unpushed walking turns no stance sole by more
    than 0.1 deg (measured; the threshold is 3). Constructed without the IK's yaw row
    (``WholeBodyParams.yaw_momentum`` 0): with it the upper body turns against the swing,
    the sole is not asked for the swing's yaw reaction, and the point contacts survive
    this push too."""
    sc, t = _on_the_spot_diagonal_push()
    assert not run_mujoco(sc, shadows=False).fell

    def point_contacts(scenario):
        model = plant_model(scenario)
        for name in ("left_sole", "right_sole"):
            model.geom(name).condim[0] = 3
        return model

    monkeypatch.setattr(wholebody, "plant_model", point_contacts)
    result = run_mujoco(sc, shadows=False, params=WholeBodyParams(yaw_momentum=0.0))
    fa = analyse(result, sc)
    assert result.fell
    causes = [e["cause"] for e in fa["events"]]
    spin = fa["events"][causes.index("foot_spinning")]
    assert "right stance sole" in spin["detail"] and spin["t"] < t + 0.25
    for later in ("landing_unreachable", "foot_slipping", "dcm_outside_capture_region"):
        assert later not in causes or causes.index("foot_spinning") < causes.index(later)


def test_swing_limits_come_from_the_model():
    """SwingLimits' numbers are the model's: joint speed limit and hip-pitch torque over the
    leg's inertia, times the hip-to-sole lever."""
    from pushsim.sim.robot.ik import MAX_JOINT_SPEED

    model = load_model()
    data = home_data(model)
    mujoco.mj_forward(model, data)
    j = model.joint("left_hip_pitch").id
    anchor, axis = data.xanchor[j], data.xaxis[j]
    inertia = 0.0
    for name in ("left_thigh", "left_shank", "left_ankle_link", "left_foot"):
        b = model.body(name).id
        r = data.xipos[b] - anchor
        r_perp = r - axis * (r @ axis)
        rot = data.ximat[b].reshape(3, 3)
        inertia += axis @ rot @ np.diag(model.body_inertia[b]) @ rot.T @ axis + \
            model.body_mass[b] * (r_perp @ r_perp)
    sole = data.site_xpos[model.site("left_sole_site").id] - anchor
    lever = np.linalg.norm(sole - axis * (sole @ axis))
    torque = model.actuator_forcerange[model.actuator("left_hip_pitch").id, 1]
    lim = SwingLimits()
    assert lim.max_speed == pytest.approx(MAX_JOINT_SPEED * lever, rel=0.01)
    assert lim.max_acc == pytest.approx(torque / inertia * lever, rel=0.01)


def test_quintic_demand_of_a_rest_to_rest_move():
    """From rest to rest over d in T: peaks 15/8 d/T and 10/sqrt(3) d/T² (closed form)."""
    d, T = 0.3, 0.4
    speed, acc = quintic_demand(np.zeros(2), np.zeros(2), np.zeros(2), np.array([d, 0.0]), T)
    assert speed == pytest.approx(15 / 8 * d / T, rel=0.01)
    assert acc == pytest.approx(10 / np.sqrt(3) * d / T**2, rel=0.01)
    assert quintic_demand(np.zeros(2), np.zeros(2), np.zeros(2), np.array([d, 0.0]), 0.0) == \
        (np.inf, np.inf)
