"""The E2-DR-class robot model: how to load it, and its facts.

The MJCF is ``models/e2dr/e2dr.xml`` (robot) with ``models/e2dr/scene.xml``
(robot + floor + light), package data (:mod:`pushsim.sim.config.resources`). Both MuJoCo
and Pinocchio load the same robot file.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from pushsim.sim.config.resources import MODEL_DIR

ROBOT_XML = MODEL_DIR / "e2dr.xml"
SCENE_XML = MODEL_DIR / "scene.xml"
HOME_KEY = "home"
SIDES = ("left", "right")

# Sole rectangle about the ankle axis projection (the ``<side>_sole_site``) [m].
MASS = 85.0  # [kg] the E2-DR-class robot (tests/test_model.py checks the MJCF sums to it)
SOLE_X = (-0.08, 0.14)
SOLE_Y = (-0.06, 0.06)


class ModelNotFoundError(FileNotFoundError):
    """The model folder is missing (for example a non-editable install)."""


def _require(path: Path) -> Path:
    if not path.is_file():
        raise ModelNotFoundError(
            f"robot model not found at {path}; it ships inside the pushsim package "
            "(reinstall it), or set PUSHSIM_MODEL_DIR to a models/e2dr folder"
        )
    return path


def load_model(scene: bool = True) -> mujoco.MjModel:
    """Load the scene (robot on a floor) or the robot file alone.

    Args:
        scene: True for ``scene.xml`` (what simulations use), False for ``e2dr.xml``.

    Returns:
        A freshly compiled ``MjModel``.
    """
    return mujoco.MjModel.from_xml_path(str(_require(SCENE_XML if scene else ROBOT_XML)))


@cache
def robot_body_names() -> frozenset[str]:
    """Names of the robot's bodies (what a push may act on)."""
    model = load_model(scene=False)
    return frozenset(model.body(i).name for i in range(1, model.nbody))


@cache
def body_arm(body: str) -> float:
    """The height [m] of ``body``'s CoM above the robot's, in the ``home`` keyframe.

    The torso's is 0.289 m, the pelvis's -0.021 m (the robot's CoM is at 0.871 m).

    Raises:
        KeyError: The robot has no body ``body``.
    """
    model = load_model(scene=False)
    data = home_data(model)
    root = model.body("pelvis").id
    return float(data.xipos[model.body(body).id][2] - data.subtree_com[root][2])


def home_data(model: mujoco.MjModel) -> mujoco.MjData:
    """``MjData`` reset to the ``home`` keyframe with kinematics and CoM computed."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(HOME_KEY).id)
    mujoco.mj_forward(model, data)
    return data


def actuated_joints(model: mujoco.MjModel) -> list[str]:
    """Names of the hinge joints, in qpos order (the free joint excluded)."""
    return [model.joint(j).name for j in range(model.njnt)
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]


def geom_top(model: mujoco.MjModel, data: mujoco.MjData, groups: tuple[int, ...] = (2,)) -> float:
    """Highest point [m] of the geoms in ``groups`` (visual geoms by default).

    Boxes use their eight corners, spheres and capsules their radius about the
    end points, cylinders their rim; planes are ignored.
    """
    top = -np.inf
    for g in range(model.ngeom):
        if model.geom_group[g] not in groups:
            continue
        kind, size = model.geom_type[g], model.geom_size[g]
        pos, rot = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            z = pos[2] + np.abs(rot[2]) @ size
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            z = pos[2] + size[0]
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            z = pos[2] + abs(rot[2, 2]) * size[1] + size[0]
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            z = pos[2] + abs(rot[2, 2]) * size[1] + np.hypot(rot[2, 0], rot[2, 1]) * size[0]
        else:
            continue
        top = max(top, float(z))
    return top


class ModelInfo(NamedTuple):
    """Facts of the robot in its home pose."""

    n_actuated: int
    joints: list[str]
    actuators: list[str]
    sensors: list[tuple[str, str, int]]  # name, type, dimension
    mass: float  # [kg]
    height: float  # [m] top of the head above the floor
    com: np.ndarray  # [m] world frame
    ankle_midpoint: np.ndarray  # [m] midpoint of the two ankle axes, world frame


def model_info() -> ModelInfo:
    """Collect the model's facts from the scene in the home keyframe."""
    model = load_model()
    data = home_data(model)
    sensors = [(model.sensor(i).name,
                mujoco.mjtSensor(model.sensor_type[i]).name.removeprefix("mjSENS_").lower(),
                int(model.sensor_dim[i])) for i in range(model.nsensor)]
    pelvis = model.body("pelvis").id
    ankles = np.mean([data.site(f"{s}_ankle").xpos for s in SIDES], axis=0)
    return ModelInfo(
        n_actuated=model.nu,
        joints=actuated_joints(model),
        actuators=[model.actuator(i).name for i in range(model.nu)],
        sensors=sensors,
        mass=float(model.body_subtreemass[pelvis]),
        height=geom_top(model, data),
        com=data.subtree_com[pelvis].copy(),
        ankle_midpoint=ankles,
    )
