"""What the controller may read: IMU, ankle force/torque sensors, joint encoders.

* Inclination from the IMU's orientation (``imu_quat``, the pelvis) as roll and
  pitch [rad] about the world x and y axes after removing yaw; rates from the gyro.
* Each foot's ground-reaction wrench from its ankle F/T sensor (MuJoCo reports the
  force the shank exerts on the foot, in the ankle frame; the ground's is its
  negative, the foot's 1.6 kg weight neglected) and its centre of pressure on the
  sole, 0.09 m below the sensor: ``p = (-tau_y - f_x d, tau_x - f_y d) / f_z``.
  The wrench goes to the world through the robot's own kinematics
  (:meth:`pushsim.sim.robot.estimator.ComEstimator.ankle`): the IMU's attitude, the
  encoders, and the foot's sole where the controller believes it stands (its
  foothold, leg odometry), never the simulator's poses.
* The measured ZMP of both feet: the CoPs weighted by vertical force.

The readings are a sensor-data vector (``data.sensordata``, or what
:class:`pushsim.sim.robot.realism.Sensing` made of it: noisy and late), nothing else of
``MjData``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

from pushsim.sim.robot.conventions import quat_to_matrix
from pushsim.sim.robot.estimator import ComEstimator
from pushsim.stabilizer.ankle import FootWrench

ANKLE_HEIGHT = 0.09  # [m] F/T sensor above the sole
CONTACT_FORCE = 20.0  # [N] vertical force above which a foot counts as loaded


class Readings(NamedTuple):
    """One control tick's sensor readings (world frame, yaw removed from the tilt)."""

    roll: float
    pitch: float
    roll_rate: float
    pitch_rate: float
    left: FootWrench
    right: FootWrench
    zmp: np.ndarray  # [m] (2,) measured ZMP of both feet (nan if nothing loaded)
    q: np.ndarray  # joint encoders [rad] (33,)
    quat: np.ndarray  # IMU attitude, wxyz
    attitude: np.ndarray  # the same as a rotation matrix (3, 3), world from IMU
    gyro: np.ndarray  # IMU angular velocity in its own frame (the pelvis's) [rad/s]


class SensorMap:
    """Sensor addresses of one model, looked up once."""

    def __init__(self, model: mujoco.MjModel):
        def adr(name: str) -> int:
            return int(model.sensor_adr[model.sensor(name).id])

        self.quat = adr("imu_quat")
        self.gyro = adr("imu_gyro")
        self.feet = {s: (adr(f"{s}_foot_force"), adr(f"{s}_foot_torque"))
                     for s in ("left", "right")}
        self.joints = np.array([adr(f"{model.joint(j).name}_pos") for j in range(1, model.njnt)])

    def read(self, sd: np.ndarray, kinematics: ComEstimator,
             footholds: list[np.ndarray]) -> Readings:
        """Readings from a sensor-data vector ``sd``.

        Args:
            sd: ``data.sensordata`` as the controller gets it.
            kinematics: The controller's estimator; its kinematics are set to this
                reading's attitude (corrected by the tilt error the estimator has learnt)
                and encoders (:meth:`ComEstimator.kinematics`); the readings carry that
                corrected attitude.
            footholds: Where each sole (left, right) stands, xy [m] (the plan's feet,
                re-based by leg odometry at each touch-down).
        """
        q = sd[self.joints]  # (fancy indexing: a copy)
        quat = kinematics.kinematics(sd[self.quat:self.quat + 4].copy(), q)
        rot = quat_to_matrix(quat)
        # roll and pitch of the attitude with its yaw removed, Rz(-yaw) rot: whose last row
        # is rot's (0 x + 0 y + 1 z, exactly)
        r20, r21, r22 = rot[2].tolist()
        roll = math.atan2(r21, r22)
        pitch = math.atan2(-r20, math.hypot(r21, r22))
        gyro_world = rot @ sd[self.gyro:self.gyro + 3]
        feet = [self._foot(sd, *self.feet[side], *kinematics.ankle(i, footholds[i]))
                for i, side in enumerate(("left", "right"))]
        fz = sum(f.force_z for f in feet if f.loaded)
        zmp = (np.asarray(sum(f.force_z * f.cop for f in feet if f.loaded) / fz) if fz > 0
               else np.full(2, np.nan))
        return Readings(roll, pitch, float(gyro_world[0]), float(gyro_world[1]), feet[0], feet[1],
                        zmp, q, quat, rot, sd[self.gyro:self.gyro + 3].copy())

    @staticmethod
    def _foot(sd: np.ndarray, f_adr: int, t_adr: int, pos: np.ndarray,
              rot: np.ndarray) -> FootWrench:
        """A foot's wrench in the world, its ankle frame at ``pos``, ``rot``."""
        f = -sd[f_adr:f_adr + 3]  # ground on foot, ankle frame
        tau = -sd[t_adr:t_adr + 3]
        if f[2] <= CONTACT_FORCE:
            return FootWrench(max(float(f[2]), 0.0), pos[:2].copy(), False)
        d = ANKLE_HEIGHT
        local = np.array([(-tau[1] - f[0] * d) / f[2], (tau[0] - f[1] * d) / f[2], -d])
        world = pos + rot @ local
        return FootWrench(float((rot @ f)[2]), world[:2], True)
