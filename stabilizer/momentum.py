"""The whole body's angular momentum in the desired model and in the measured state.

The paper's stabilizer works on two LIPs, which carry no angular momentum. The robot
does: its swing leg swings 16.5 kg at an offset from the CoM, and a push on the torso,
0.29 m above the CoM, gives it ``0.29 m x J`` of angular momentum besides ``J`` of
linear momentum. Two laws bring it in, both from the centroidal dynamics of
:func:`pushsim.stabilizer.laws.momentum_accel`:

* :class:`MomentumFeed`, the reference's side: the CoM acceleration the IK reference's
  angular momentum rate adds to the LIP, integrated by the desired model, and the DCM
  offset its angular momentum gives the planner's request
  (:func:`pushsim.stabilizer.laws.momentum_dcm_offset`);
* :func:`push_velocity`, the measured side: the measured angular momentum beyond the
  reference's becomes CoM velocity as the ground takes it out
  (:func:`pushsim.stabilizer.laws.momentum_velocity`); the stabilizer is given it at
  once instead of when it shows in the CoM.

Both are held still for a few control ticks after a touch-down, when the reference's
momentum jumps to the re-based foothold (leg odometry), which is no motion of the
robot's: the caller says so with ``held``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pushsim.stabilizer.hip import deadzone, to_heading, to_world
from pushsim.stabilizer.laws import momentum_accel, momentum_dcm_offset, momentum_velocity


def push_velocity(measured: npt.ArrayLike, reference: npt.ArrayLike, yaw: float,
                  stored: np.ndarray | None, gain: float, deadband: float, mass: float,
                  height: float) -> np.ndarray | np.floating:
    """What the push's angular momentum will add to the CoM's velocity [m/s], world x, y.

    The measured centroidal angular momentum beyond the reference's, less what the hip
    strategy's trunk holds (``stored``, heading frame; None: no hip strategy), past
    ``deadband`` [N·m·s] in each axis of the heading frame, through
    :func:`pushsim.stabilizer.laws.momentum_velocity`, times ``gain`` (1 is the physics).
    Zero (a scalar) inside the deadband: unpushed, the servos' tracking lag stays in it.

    Args:
        measured: Measured centroidal angular momentum x, y [N·m·s], world.
        reference: The IK reference's, x, y [N·m·s], world.
        yaw: Heading [rad] of the frame the deadband is taken in.
        stored: The hip strategy's stored momentum (roll, pitch) [N·m·s], or None.
        gain: Gain on the term [-].
        deadband: Excess left out per axis [N·m·s].
        mass: Total mass [kg].
        height: CoM height [m].
    """
    excess = to_heading(np.asarray(measured) - np.asarray(reference), yaw)
    if stored is not None:
        excess = excess - stored
    over = deadzone(excess, deadband)
    if not over.any():
        return np.float64(0.0)
    return gain * momentum_velocity(to_world(over, yaw), mass, height)


class MomentumFeed:
    """The reference's angular momentum into the desired model: a CoM acceleration, a DCM offset.

    The desired model then moves the CoM as the whole body does with its ZMP at the
    modified one, instead of the stabilizer moving that ZMP to make up for the swing
    leg; and the planner is given the DCM shifted by what that momentum will give back
    at the landing. ``L`` is low-passed with ``time_constant`` first (its rate is the
    filtered ``L``'s difference per tick), and held while ``held``.
    """

    def __init__(self, gain: float, time_constant: float, mass: float, height: float,
                 omega: float):
        """``gain`` [-] (1 is the physics, 0 off); ``time_constant`` [s]; the LIP's facts."""
        self.gain, self.time_constant = gain, time_constant
        self.mass, self.height, self.omega = mass, height, omega
        self.filtered: np.ndarray | None = None  # low-passed L x, y [N·m·s], world
        self.dcm_offset = np.zeros(2)  # [m] what the planner's request adds to the DCM

    def update(self, ang: np.ndarray, held: bool, dt: float) -> np.ndarray:
        """One tick of the reference's momentum ``ang`` (x, y [N·m·s]); the CoM accel [m/s²].

        Also sets :attr:`dcm_offset` [m] for the planner's next request.
        """
        if self.filtered is None:
            self.filtered = ang.copy()
        before = self.filtered.copy()
        if not held:
            self.filtered += (ang - self.filtered) * (dt / (self.time_constant + dt))
        rate = (self.filtered - before) / dt
        self.dcm_offset = self.gain * momentum_dcm_offset(self.filtered, self.mass,
                                                          self.height, self.omega)
        return self.gain * momentum_accel(rate, self.mass, self.height)
