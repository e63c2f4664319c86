"""CoM estimate from what a robot can sense: IMU attitude + joint encoders + the contact.

Pinocchio computes the CoM and the sole points for the measured configuration
(base orientation from the IMU, joint angles from the encoders; base position
arbitrary). The robot stands on its support foot, whose position is the
foothold the plan put it on, so the CoM relative to that sole, added to the
foothold, is the CoM in the world (leg odometry, no slip assumed). In double
support the two feet's estimates are averaged, weighted by their vertical forces.

This is the paper's inclination error (its Fig. 4) computed through the whole
kinematic chain instead of one pendulum angle: here the servos' deflection
under load moves the CoM by centimetres while the pelvis tilts by a fraction
of a degree, which the single-pendulum reading would miss.

The IMU's attitude carries its own error (a bias, a slow wander; ``pushsim.sim.robot.realism``),
which tilts every CoM estimate by the CoM height times it (3 mm for 0.2°). The loaded
soles lie flat on the floor, so, seen through the IMU's attitude and the encoders, a sole
that looks tilted shows that error: :meth:`ComEstimator.level` learns it over a second,
and the attitude is corrected by it before the kinematics (the fast part stays the
IMU's, the slow part becomes the legs').

The centroidal angular momentum (:meth:`ComEstimator.angular_momentum`, for the hip
strategy, :mod:`pushsim.stabilizer.hip`) comes from the same kinematics with the IMU's
gyro as the base's angular velocity and the encoders' differences over the tick as the
joint rates. About the CoM it does not depend on the base's linear velocity, which
the robot cannot sense.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pushsim.planner.gait import LEFT, RIGHT, Phase
from pushsim.sim.robot.conventions import turned, wxyz_to_xyzw
from pushsim.sim.robot.model import ROBOT_XML

SOLES = ("left_sole_site", "right_sole_site")
ANKLES = ("left_ankle", "right_ankle")  # the F/T sensors' sites
LEVEL_GATE = 0.015  # [rad] a sole's apparent tilt beyond which it is not taken as flat


def scale_inertias(model: pin.Model, factors: dict[str, float]) -> None:
    """Scale each named body's mass and inertia in a Pinocchio model built from the MJCF.

    Every body of the robot has a joint of its own, so a body's inertia is its joint's.
    """
    for name, f in factors.items():
        if f == 1.0:
            continue
        joint = model.frames[model.getFrameId(name, pin.BODY)].parentJoint
        inertia = model.inertias[joint]
        model.inertias[joint] = pin.Inertia(f * inertia.mass, inertia.lever.copy(),
                                            f * inertia.inertia)


class ComEstimator:
    """CoM position and (filtered) velocity from IMU quaternion, encoders and footholds.

    Args:
        velocity_filter: Time constant of the velocity's low-pass [s].
        mass_factors: The controller's link masses over the model file's, by body name
            (:func:`pushsim.sim.robot.realism.mass_factors`; None: the file's).
        level_time: Time constant [s] over which the IMU's tilt error is learnt from the
            loaded soles (:meth:`level`); None: the IMU is taken as it reads.
    """

    def __init__(self, velocity_filter: float = 0.02,
                 mass_factors: dict[str, float] | None = None,
                 level_time: float | None = None):
        self.model = pin.buildModelFromMJCF(str(ROBOT_XML))
        if mass_factors is not None:
            scale_inertias(self.model, mass_factors)
        self.data = self.model.createData()
        self.soles = [self.model.getFrameId(s) for s in SOLES]
        self.ankles = [self.model.getFrameId(s) for s in ANKLES]
        self.tc = velocity_filter
        self.x: np.ndarray | None = None
        self.v = np.zeros(2)
        self._q = np.zeros(self.model.nq)
        self._qk = np.zeros(self.model.nq)  # kinematics()'s configuration
        self._placed = [*self.soles, *self.ankles]
        self._v = np.zeros(self.model.nv)
        self._joints: np.ndarray | None = None  # the last tick's encoders (joint rates)
        self._com = np.zeros(3)
        self._seen: tuple | None = None  # the arrays the kinematics were computed for
        self.level_time = level_time
        self.tilt_error = np.zeros(2)  # [rad] the IMU's roll, pitch error, world x, y (level)

    def kinematics(self, quat_wxyz: np.ndarray, joints: np.ndarray) -> np.ndarray:
        """Set the kinematics to the measured configuration (base at the origin).

        The IMU's attitude is first corrected by the tilt error :meth:`level` has found
        (none until it has). Returns the attitude used, wxyz (the same array if no
        correction).
        """
        if self.tilt_error[0] != 0.0 or self.tilt_error[1] != 0.0:
            quat_wxyz = turned(quat_wxyz, (-self.tilt_error[0], -self.tilt_error[1], 0.0))
        q = self._qk  # the base at the origin: its first three stay zero
        q[3:7] = wxyz_to_xyzw(quat_wxyz)
        q[7:] = joints
        pin.forwardKinematics(self.model, self.data, q)
        for fid in self._placed:  # the frames read here: soles and ankles
            pin.updateFramePlacement(self.model, self.data, fid)
        self._com = pin.centerOfMass(self.model, self.data, True)  # of those kinematics
        self._seen = (quat_wxyz, joints)
        return quat_wxyz

    def level(self, weights: list[float], dt: float) -> None:
        """Learn the IMU's tilt error from the loaded soles, which lie flat on the floor.

        Seen through the last :meth:`kinematics` (the corrected attitude and the
        encoders), a sole flat on the floor looks tilted by what is left of the
        attitude's error about the world's x and y axes: its z axis is
        ``(w_y, -w_x, 1)``. The error estimate integrates that, over ``level_time``,
        weighted by each sole's share of the load; a residual over ``LEVEL_GATE`` (a
        sole rolling on its edge, which the kinematics cannot tell from an IMU error)
        is not learnt from.
        """
        if self.level_time is None:
            return
        total = sum(weights)
        if total <= 0.0:
            return
        residual = np.zeros(2)
        for fid, w in zip(self.soles, weights, strict=True):
            z = self.data.oMf[fid].rotation[:, 2]
            residual += (w / total) * np.array([-z[1], z[0]])
        if float(np.abs(residual).max()) < LEVEL_GATE:
            self.tilt_error += residual * (dt / self.level_time)

    def ankle(self, foot: int, foothold: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The ankle frame of ``foot`` (0 left, 1 right) in the world: position, rotation.

        With the foot's sole on the floor at ``foothold`` (xy [m]) and the rest as the
        last :meth:`kinematics` see it: where the F/T sensor is, as far as the robot knows.
        """
        a, s = self.data.oMf[self.ankles[foot]], self.data.oMf[self.soles[foot]]
        pos = a.translation - s.translation
        pos[:2] += foothold
        return pos, a.rotation.copy()

    def update(self, quat_wxyz: np.ndarray, joints: np.ndarray, footholds: list[np.ndarray],
               weights: list[float], dt: float) -> tuple[np.ndarray, np.ndarray]:
        """CoM xy [m] and its velocity [m/s]; ``footholds``/``weights`` per sole (left, right).

        The kinematics are those of the last :meth:`kinematics` call if it was given these
        very arrays (the sensor map's reading), else computed here.
        """
        if self._seen is None or self._seen[0] is not quat_wxyz or self._seen[1] is not joints:
            self.kinematics(quat_wxyz, joints)
        com = self._com
        total = sum(weights)
        est = np.zeros(2)
        for fid, hold, w in zip(self.soles, footholds, weights, strict=True):
            est += (w / total) * (hold + (com - self.data.oMf[fid].translation)[:2])
        if self.x is not None:
            raw = (est - self.x) / dt
            self.v = self.v + (raw - self.v) * (dt / (self.tc + dt))
        self.x = est
        return est, self.v.copy()

    def angular_momentum(self, quat_wxyz: np.ndarray, joints: np.ndarray, gyro: np.ndarray,
                         dt: float) -> np.ndarray:
        """Centroidal angular momentum [N·m·s], world axes, (3,), from the IMU and encoders.

        ``gyro``: the IMU's angular velocity in its own frame (the pelvis's) [rad/s]; the
        joint rates are the encoders' change since the last call over ``dt`` (zero at
        the first call).
        """
        q, v = self._q, self._v
        q[3:7] = wxyz_to_xyzw(quat_wxyz)
        q[7:] = joints
        v[3:6] = gyro
        v[6:] = 0.0 if self._joints is None else (joints - self._joints) / dt
        self._joints = np.array(joints, float)
        return np.array(pin.computeCentroidalMomentum(self.model, self.data, q, v).angular)

    def sole_offset(self, stance: int, other: int) -> np.ndarray:
        """Where sole ``other`` is seen from sole ``stance`` (xy [m], 0 left, 1 right).

        From the last update's measured kinematics: where a foot touched down.
        """
        a, b = self.data.oMf[self.soles[stance]], self.data.oMf[self.soles[other]]
        return (b.translation - a.translation)[:2].copy()


def anchor_weights(phase: Phase, load_left: float, load_right: float) -> list[float]:
    """How much each foot (left, right) anchors the CoM estimate.

    In single support the stance foot alone; in double support each by its load [N] (the
    more a foot carries, the less it slips), evenly when the feet carry nothing (1 N in
    all: airborne).
    """
    if phase.kind == "ss":
        return [float(phase.stance == LEFT), float(phase.stance == RIGHT)]
    return [load_left, load_right] if load_left + load_right > 1.0 else [0.5, 0.5]
