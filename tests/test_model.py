"""Facts of the E2-DR-class model: structure, size, mass, feet, sensors, servos."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from pushsim.sim.robot.model import (
    MODEL_DIR,
    ROBOT_XML,
    SIDES,
    SOLE_X,
    SOLE_Y,
    actuated_joints,
    home_data,
    model_info,
)

LEG = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
ARM = ("scapula_yaw", "shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow_pitch",
       "wrist_yaw", "wrist_pitch", "wrist_roll")
EXPECTED_JOINTS = (
    [f"{s}_{j}" for s in SIDES for j in LEG] + ["torso_yaw", "torso_pitch", "head_pitch"]
    + [f"{s}_{j}" for s in SIDES for j in (*ARM, "gripper")]
)


def test_folder_layout():
    for name in ("e2dr.xml", "scene.xml", "README.md", "LICENSE", "CHANGELOG.md"):
        assert (MODEL_DIR / name).is_file(), f"models/e2dr/{name} is missing"


def test_generated_file_is_current():
    """e2dr.xml is exactly what make_e2dr.py produces from its tables."""
    script = MODEL_DIR / "make_e2dr.py"
    res = subprocess.run([sys.executable, str(script), "--check"], check=False, capture_output=True)
    assert res.returncode == 0, "e2dr.xml differs from make_e2dr.py output; re-run the script"


def test_joints_and_actuators(model):
    assert model.nu == 33
    assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE and model.nq == 7 + 33
    assert actuated_joints(model) == EXPECTED_JOINTS
    for i in range(model.nu):
        joint = model.joint(model.actuator_trnid[i, 0]).name
        assert model.actuator(i).name == joint
        assert model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_AFFINE  # position servo


def test_dof_split(model):
    legs = [j for j in EXPECTED_JOINTS if j.split("_", 1)[1] in LEG]
    arms = [j for j in EXPECTED_JOINTS if j.split("_", 1)[-1] in ARM]
    assert (len(legs), len(arms)) == (12, 16)


def test_mass_height_com():
    info = model_info()
    assert info.mass == pytest.approx(85.0, rel=0.01)
    assert info.height == pytest.approx(1.68, abs=0.02)
    assert 0.80 <= info.com[2] <= 0.90
    np.testing.assert_allclose(info.com[:2], info.ankle_midpoint[:2], atol=1e-4)


def test_every_body_has_explicit_inertial():
    root = ET.parse(ROBOT_XML).getroot()
    for body in root.iter("body"):
        inertial = body.find("inertial")
        assert inertial is not None, body.get("name")
        assert float(inertial.get("mass")) > 0


def test_segment_masses_plausible(model):
    """Human-sized split: legs 35-42 %, arms 10-16 %, pelvis + trunk + head 45-55 %."""
    total = model.body_subtreemass[model.body("pelvis").id]
    share = lambda *bodies: sum(model.body_subtreemass[model.body(b).id] for b in bodies) / total  # noqa: E731
    assert 0.35 <= share("left_hip_yaw_link", "right_hip_yaw_link") <= 0.42
    assert 0.10 <= share("left_scapula", "right_scapula") <= 0.16
    assert 0.45 <= 1 - share("left_hip_yaw_link", "right_hip_yaw_link", "left_scapula",
                             "right_scapula") <= 0.55


def test_named_bodies_and_sites(model):
    for name in ("pelvis", "torso", "head", "left_foot", "right_foot"):
        model.body(name)
    for name in ("imu", "left_ankle", "right_ankle", "left_sole_site", "right_sole_site"):
        model.site(name)


@pytest.mark.parametrize("side", SIDES)
def test_sole_geometry(model, home, side):
    """Sole 0.22 x 0.12 m, ankle 0.08 m ahead of the heel, flat on the floor at home."""
    sole = model.geom(f"{side}_sole")
    assert model.geom_type[sole.id] == mujoco.mjtGeom.mjGEOM_BOX
    hx, hy, hz = model.geom_size[sole.id]
    assert (2 * hx, 2 * hy) == pytest.approx((0.22, 0.12))
    site = home.site(f"{side}_sole_site")
    center = home.geom_xpos[sole.id]
    rot = home.geom_xmat[sole.id].reshape(3, 3)
    np.testing.assert_allclose(rot, np.eye(3), atol=1e-6)  # flat and straight
    assert center[2] - hz == pytest.approx(0.0, abs=1e-6)  # bottom on the floor
    assert site.xpos[2] == pytest.approx(0.0, abs=1e-6)
    heel, toe = center[0] - hx - site.xpos[0], center[0] + hx - site.xpos[0]
    assert (heel, toe) == pytest.approx(SOLE_X)
    assert (center[1] - hy - site.xpos[1], center[1] + hy - site.xpos[1]) == pytest.approx(SOLE_Y)
    assert model.geom_friction[sole.id][0] == pytest.approx(1.0)
    assert model.geom_solref[sole.id][0] >= 2 * model.opt.timestep


def test_only_robot_floor_contacts(model):
    """Robot geoms collide with the floor and, by contype, never with each other (the legs'
    contacts are explicit pairs, below)."""
    floor = model.geom("floor").id
    for g in range(model.ngeom):
        if g == floor or model.geom_bodyid[g] == 0:
            continue
        for h in range(g + 1, model.ngeom):
            if model.geom_bodyid[h] == 0:
                continue
            ct = (model.geom_contype[g] & model.geom_conaffinity[h]) or (
                model.geom_contype[h] & model.geom_conaffinity[g])
            assert not ct, (model.geom(g).name, model.geom(h).name)
    soles = [model.geom(f"{s}_sole").id for s in SIDES]
    for g in soles:
        assert model.geom_contype[g] & model.geom_conaffinity[floor]


def test_the_legs_collide_with_each_other(model):
    """Model 0.4.0: the left leg's thigh, shank and sole collide with the right leg's (nine
    explicit pairs), so a leg swung across the other meets it: with both hips rolled in
    as far as they go, the thighs touch."""
    names = {(model.geom(int(a)).name, model.geom(int(b)).name)
             for a, b in zip(model.pair_geom1, model.pair_geom2, strict=True)}
    parts = ("thigh_geom", "shank_geom", "sole")
    assert names == {(f"left_{a}", f"right_{b}") for a in parts for b in parts}
    data = home_data(model)
    for side, inward in (("left", -0.4), ("right", 0.4)):
        data.joint(f"{side}_hip_roll").qpos[0] = inward
    mujoco.mj_forward(model, data)
    legs = [(model.geom(c.geom1).name, model.geom(c.geom2).name) for c in data.contact[:data.ncon]]
    assert ("left_thigh_geom", "right_thigh_geom") in legs


def test_soles_hold_a_shove_and_a_twist_without_creeping(model):
    """Standing at home under its servos, a shove of 10 % of the weight on the pelvis and a
    20 N*m twist about the vertical, held 1 s, far inside Coulomb friction (mu = 1): the
    soles move < 0.2 mm and turn < 0.1 deg. The contacts are elliptic Coulomb cones with
    torsional friction (condim 4, the 0.02 m the model declares) and frictional
    impedance 10 times the normal's; with the point contacts of the model before 0.3.0
    (pyramidal, condim 3, impratio 1) they crept 1.5 mm and 0.79 deg here."""
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and model.opt.impratio >= 10
    data = home_data(model)
    for _ in range(200):
        mujoco.mj_step(model, data)
    site, pelvis = model.site("left_sole_site").id, model.body("pelvis").id
    p0 = data.site_xpos[site].copy()
    yaw0 = np.arctan2(data.site_xmat[site][3], data.site_xmat[site][0])
    weight = float(np.sum(model.body_mass)) * 9.81
    data.xfrc_applied[pelvis] = [0.1 * weight, 0.0, 0.0, 0.0, 0.0, 20.0]
    for _ in range(1000):
        mujoco.mj_step(model, data)
    assert all(data.contact[i].dim == 4 for i in range(data.ncon)) and data.ncon >= 8
    assert np.linalg.norm(data.site_xpos[site][:2] - p0[:2]) < 2e-4
    yaw = np.arctan2(data.site_xmat[site][3], data.site_xmat[site][0])
    assert abs(np.degrees(yaw - yaw0)) < 0.1


def test_sensors(model):
    kinds = {model.sensor(i).name: mujoco.mjtSensor(model.sensor_type[i])
             for i in range(model.nsensor)}
    assert kinds["imu_quat"] == mujoco.mjtSensor.mjSENS_FRAMEQUAT
    assert kinds["imu_gyro"] == mujoco.mjtSensor.mjSENS_GYRO
    assert kinds["imu_acc"] == mujoco.mjtSensor.mjSENS_ACCELEROMETER
    for side in SIDES:
        assert kinds[f"{side}_foot_force"] == mujoco.mjtSensor.mjSENS_FORCE
        assert kinds[f"{side}_foot_torque"] == mujoco.mjtSensor.mjSENS_TORQUE
    for joint in EXPECTED_JOINTS:
        assert kinds[f"{joint}_pos"] == mujoco.mjtSensor.mjSENS_JOINTPOS
        assert kinds[f"{joint}_vel"] == mujoco.mjtSensor.mjSENS_JOINTVEL


def test_servo_parameters_in_humanoid_range(model):
    """Torque limits 10-400 N·m, armature 0.005-0.5 kg·m², kp > 0, kv > 0, legs the stiffest."""
    for i in range(model.nu):
        j = model.actuator_trnid[i, 0]
        torque = model.actuator_forcerange[i, 1]
        assert model.actuator_forcelimited[i] and 10 <= torque <= 400
        assert 0.005 <= model.dof_armature[model.jnt_dofadr[j]] <= 0.5
        assert model.actuator_gainprm[i, 0] > 0 and model.actuator_biasprm[i, 2] < 0
        assert model.actuator_ctrllimited[i]
        np.testing.assert_allclose(model.actuator_ctrlrange[i], model.jnt_range[j])
    knee = model.actuator("left_knee").id
    assert model.actuator_gainprm[knee, 0] == model.actuator_gainprm[:, 0].max()


def test_home_keyframe(model, home):
    key = model.key("home")
    np.testing.assert_array_equal(key.ctrl, key.qpos[7:])  # ctrl equals the joint targets
    knee = [home.joint(f"{s}_knee").qpos[0] for s in SIDES]
    assert all(k > 0.3 for k in knee)  # knees bent
    for _ in range(10):  # settle onto the floor (the soles start exactly touching it)
        mujoco.mj_step(model, home)
    assert home.ncon == 8  # four sole corners per foot touch the floor, nothing else
    floor = model.geom("floor").id
    soles = {model.geom(f"{s}_sole").id for s in SIDES}
    assert all({c.geom1, c.geom2} - {floor} <= soles for c in home.contact[: home.ncon])
