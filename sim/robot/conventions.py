"""The one place where MuJoCo, Pinocchio and Rerun conventions are converted.

* Quaternions: MuJoCo stores ``[w x y z]`` (free-joint ``qpos[3:7]``),
  Pinocchio and Rerun use ``[x y z w]``.
* Free-joint velocity: MuJoCo's ``qvel[:3]`` is the linear velocity of the
  base origin in the **world** frame and ``qvel[3:6]`` the angular velocity in
  the **base** frame; Pinocchio's free-flyer ``v[:6]`` has both in the base
  frame, so ``v[:3] = R.T @ qvel[:3]``.
* Joint order: ``pin.buildModelFromMJCF`` keeps MuJoCo's order, so the hinge
  part of ``q``/``v`` is copied unchanged.
* Small attitude errors (an IMU's, the estimator's correction of it) are rotation
  vectors about the **world** axes: :func:`turned` applies one from the left.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import numpy.typing as npt


def wxyz_to_xyzw(quat: npt.ArrayLike) -> np.ndarray:
    """MuJoCo ``[w x y z]`` -> Pinocchio/Rerun ``[x y z w]``."""
    q = np.asarray(quat, dtype=float)
    return np.concatenate([q[1:4], q[:1]])


def xyzw_to_wxyz(quat: npt.ArrayLike) -> np.ndarray:
    """Pinocchio/Rerun ``[x y z w]`` -> MuJoCo ``[w x y z]``."""
    q = np.asarray(quat, dtype=float)
    return np.concatenate([q[3:4], q[:3]])


def quat_to_matrix(wxyz: npt.ArrayLike) -> np.ndarray:
    """Rotation matrix of a unit quaternion given MuJoCo-style ``[w x y z]``."""
    q = np.asarray(wxyz, dtype=float)
    w, x, y, z = q / norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def mj_to_pin_q(qpos: npt.ArrayLike) -> np.ndarray:
    """MuJoCo ``qpos`` (free joint first) -> Pinocchio ``q``."""
    q = np.array(qpos, dtype=float)
    q[3:7] = wxyz_to_xyzw(q[3:7])
    return q


def pin_to_mj_q(q: npt.ArrayLike) -> np.ndarray:
    """Pinocchio ``q`` -> MuJoCo ``qpos``."""
    qpos = np.array(q, dtype=float)
    qpos[3:7] = xyzw_to_wxyz(qpos[3:7])
    return qpos


def mj_to_pin_v(qpos: npt.ArrayLike, qvel: npt.ArrayLike) -> np.ndarray:
    """MuJoCo ``qvel`` -> Pinocchio ``v`` (base linear velocity into the base frame)."""
    v = np.array(qvel, dtype=float)
    v[:3] = quat_to_matrix(np.asarray(qpos)[3:7]).T @ v[:3]
    return v


def pin_to_mj_v(q: npt.ArrayLike, v: npt.ArrayLike) -> np.ndarray:
    """Pinocchio ``v`` -> MuJoCo ``qvel`` (base linear velocity into the world frame)."""
    qvel = np.array(v, dtype=float)
    qvel[:3] = quat_to_matrix(xyzw_to_wxyz(np.asarray(q)[3:7])) @ qvel[:3]
    return qvel


def norm(v: np.ndarray) -> float:
    """``np.linalg.norm`` of a vector, to the bit (its sqrt of the dot), at a tenth of the cost."""
    return math.sqrt(float(v.dot(v)))


def turned(wxyz: npt.ArrayLike, rotvec: npt.ArrayLike) -> np.ndarray:
    """The unit quaternion ``[w x y z]`` turned by ``rotvec`` [rad] about the world axes.

    ``exp(rotvec) * q``, normalised; a zero turn returns a copy.
    """
    q = np.asarray(wxyz, dtype=float)
    v = np.asarray(rotvec, dtype=float)
    angle = norm(v)
    if angle == 0.0:
        return q.copy()
    dq, out = np.empty(4), np.empty(4)
    mujoco.mju_axisAngle2Quat(dq, v / angle, angle)
    mujoco.mju_mulQuat(out, dq, q)
    return out / norm(out)


def yaw_between(yaw_a: float, yaw_b: float) -> float:
    """Mean of two yaw angles [rad] (on the circle)."""
    return math.atan2(math.sin(yaw_a) + math.sin(yaw_b), math.cos(yaw_a) + math.cos(yaw_b))
