"""MuJoCo and Pinocchio load the same robot file and agree."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from pushsim.sim.robot.conventions import (
    mj_to_pin_q,
    mj_to_pin_v,
    pin_to_mj_q,
    pin_to_mj_v,
    quat_to_matrix,
)
from pushsim.sim.robot.model import ROBOT_XML, SIDES, actuated_joints

FRAMES = [f"{s}_{k}" for s in SIDES for k in ("ankle", "sole_site")] + ["imu"]


@pytest.fixture(scope="module")
def pmodel() -> pin.Model:
    return pin.buildModelFromMJCF(str(ROBOT_XML))


def random_state(model: mujoco.MjModel, rng: np.random.Generator):
    qpos = model.key("home").qpos.copy()
    qpos[:3] += rng.uniform(-0.2, 0.2, 3)
    quat = rng.standard_normal(4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    lo, hi = model.jnt_range[1:].T
    qpos[7:] = rng.uniform(lo, hi)
    qvel = rng.standard_normal(model.nv)
    return qpos, qvel


def test_same_structure(model, pmodel):
    assert (pmodel.nq, pmodel.nv) == (model.nq, model.nv)
    names = [pmodel.names[j] for j in range(2, pmodel.njoints)]
    assert names == actuated_joints(model)
    home = pmodel.referenceConfigurations["home"]
    np.testing.assert_allclose(home, mj_to_pin_q(model.key("home").qpos), atol=1e-12)


def _agree_at(model, pmodel, qpos, qvel):
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = qpos, qvel
    mujoco.mj_forward(model, data)
    mujoco.mj_subtreeVel(model, data)
    pdata = pmodel.createData()
    q, v = mj_to_pin_q(qpos), mj_to_pin_v(qpos, qvel)
    pin.forwardKinematics(pmodel, pdata, q, v)
    pin.updateFramePlacements(pmodel, pdata)
    pelvis = model.body("pelvis").id
    np.testing.assert_allclose(pin.computeTotalMass(pmodel), model.body_subtreemass[pelvis],
                               atol=1e-9)
    np.testing.assert_allclose(pin.centerOfMass(pmodel, pdata, q, v), data.subtree_com[pelvis],
                               atol=1e-9)
    np.testing.assert_allclose(pdata.vcom[0], data.subtree_linvel[pelvis], atol=1e-9)
    res = np.zeros(6)
    for name in FRAMES:
        fid = pmodel.getFrameId(name)
        np.testing.assert_allclose(pdata.oMf[fid].translation, data.site(name).xpos, atol=1e-9)
        np.testing.assert_allclose(pdata.oMf[fid].rotation, data.site(name).xmat.reshape(3, 3),
                                   atol=1e-9)
        vel = pin.getFrameVelocity(pmodel, pdata, fid, pin.LOCAL_WORLD_ALIGNED)
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, data.site(name).id,
                                 res, 0)  # [angular, linear], world frame, at the site
        np.testing.assert_allclose(vel.angular, res[:3], atol=1e-9)
        np.testing.assert_allclose(vel.linear, res[3:], atol=1e-9)


def test_home_pose_agrees(model, pmodel, home):
    _agree_at(model, pmodel, home.qpos.copy(), np.zeros(model.nv))


@pytest.mark.parametrize("seed", range(5))
def test_random_states_agree(model, pmodel, seed):
    """Mass, CoM, CoM velocity, ankle/sole/IMU frame poses and velocities to 1e-9."""
    _agree_at(model, pmodel, *random_state(model, np.random.default_rng(seed)))


def test_conversions_round_trip(model):
    rng = np.random.default_rng(7)
    for _ in range(10):
        qpos, qvel = random_state(model, rng)
        q = mj_to_pin_q(qpos)
        np.testing.assert_allclose(q[3:7], [*qpos[4:7], qpos[3]])
        np.testing.assert_allclose(pin_to_mj_q(q), qpos, atol=1e-15)
        np.testing.assert_allclose(pin_to_mj_v(q, mj_to_pin_v(qpos, qvel)), qvel, atol=1e-12)


def test_quat_to_matrix_matches_mujoco():
    rng = np.random.default_rng(3)
    for _ in range(10):
        quat = rng.standard_normal(4)
        quat /= np.linalg.norm(quat)
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, quat)
        np.testing.assert_allclose(quat_to_matrix(quat), mat.reshape(3, 3), atol=1e-14)


def test_centroidal_quantities_agree(model, pmodel):
    """CoM Jacobian and centroidal momentum (what the whole-body loop takes from Pinocchio)."""
    rng = np.random.default_rng(7)
    pdata = pmodel.createData()
    pelvis = model.body("pelvis").id
    for _ in range(3):
        qpos, qvel = random_state(model, rng)
        data = mujoco.MjData(model)
        data.qpos[:], data.qvel[:] = qpos, qvel
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        q, v = mj_to_pin_q(qpos), mj_to_pin_v(qpos, qvel)
        hg = pin.computeCentroidalMomentum(pmodel, pdata, q, v)
        mass = model.body_subtreemass[pelvis]
        np.testing.assert_allclose(hg.linear, mass * data.subtree_linvel[pelvis], atol=1e-8)
        np.testing.assert_allclose(hg.angular, data.subtree_angmom[pelvis], atol=1e-8)
        jac = np.zeros((3, model.nv))
        mujoco.mj_jacSubtreeCom(model, data, jac, pelvis)
        jp = pin.jacobianCenterOfMass(pmodel, pdata, q)
        np.testing.assert_allclose(jp @ v, jac @ qvel, atol=1e-9)  # same CoM velocity
