"""Physics sanity of the scene: Menagerie's noisy-control check and standing under gravity."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pushsim.sim.robot.model import home_data

pytestmark = pytest.mark.slow  # whole-body runs: not in the fast tier


def test_noisy_controls_no_warnings(model):
    """Step 1 s with small noisy controls about home; MuJoCo must raise no warning."""
    data = home_data(model)
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange.T
    for _ in range(int(1.0 / model.opt.timestep)):
        data.ctrl[:] = np.clip(model.key("home").ctrl + 0.05 * rng.standard_normal(model.nu),
                               lo, hi)
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning), [
        (mujoco.mjtWarning(i).name, w.number) for i, w in enumerate(data.warning) if w.number]
    assert np.all(np.isfinite(data.qpos))


def test_stands_ten_seconds(model):
    """From home, ctrl held, 10 s under gravity: pelvis height change < 1 cm, feet stay put.

    No welds, equality constraints or applied forces exist in the model or here.
    """
    assert model.neq == 0 and model.nmocap == 0
    data = home_data(model)
    assert not data.xfrc_applied.any() and not data.qfrc_applied.any()
    z0 = data.body("pelvis").xpos[2]
    feet0 = [data.body(f).xpos.copy() for f in ("left_foot", "right_foot")]
    heights = []
    for _ in range(int(10.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
        heights.append(data.body("pelvis").xpos[2])
    assert max(abs(np.array(heights) - z0)) < 0.01
    for f, p0 in zip(("left_foot", "right_foot"), feet0, strict=True):
        assert np.linalg.norm(data.body(f).xpos[:2] - p0[:2]) < 1e-3  # no sliding
    up = data.body("torso").xmat.reshape(3, 3)[:, 2]
    assert up[2] > np.cos(np.radians(2))  # trunk upright within 2 degrees
    assert all(w.number == 0 for w in data.warning)
