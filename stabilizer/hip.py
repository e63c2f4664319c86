"""The upper body keeps a push's angular momentum for a while (a hip strategy).

A push on the torso, 0.29 m above the CoM, gives the robot an angular momentum of
0.29 m times the impulse as well as its linear momentum. A controller that holds the
trunk upright hands that angular momentum to the ground at once, and the ground takes
it out only through the centroidal moment pivot leaving the ZMP, which accelerates the
CoM along the push: on a rigid body pivoting at its ankle the push acts as
``1 + 0.29 / 0.85 = 1.34`` times the same push at the CoM (the lab notebook, "Where the robot/LIP
gap is"). With the ZMP already at the sole's edge that is what decides a fall.

Instead the controller compares the measured centroidal angular momentum
(:meth:`pushsim.sim.robot.estimator.ComEstimator.angular_momentum`: IMU and encoders)
with its IK reference's. What exceeds the reference by more than ``deadband`` (the
gait's own tracking lag stays within it) is taken into a stored momentum ``S`` (heading
frame: roll, pitch), which the trunk carries by turning at ``S / inertia``: in roll the
pelvis and the torso about the stance hip, in pitch the torso about its pitch joint.
Only roll by default (``axes``): with pitch too, the map lost forward pushes in the
middle of single support on the spot (the lab notebook). The IK's CoM task keeps the
CoM where the desired model wants it, so the lower body moves the other way and the
turn stores the momentum instead of tipping the robot. ``S`` is let go to the ground
with time constant ``release``, once the push has passed and mostly after the next
touch-down has widened the support, and the trunk returns upright with the same time
constant. At ``max_angle`` the trunk stops and what it still holds goes to the ground
at once (as without this layer).

``S`` follows the excess with time constant ``follow``: ::

    S'     = deadzone(L_meas - L_ref) / follow - S / release
    angle' = S / inertia - angle / release

``inertia`` is the reference's angular momentum per unit trunk rate (the IK's whole
response, lower body included; tests/test_hip.py measures it on the model). The
desired model's angular-momentum terms
(:func:`pushsim.stabilizer.laws.momentum_accel`) leave ``S`` out: it came from the
push, not from the ground; its release is the ground's and they see it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt


class HipParams(NamedTuple):
    """The hip strategy's constants (module docstring)."""

    inertia: tuple[float, float] = (5.3, 3.2)  # [kg·m²] reference momentum per trunk rate
    deadband: float = 1.0  # [N·m·s] excess momentum left to the ground as before
    follow: float = 0.02  # [s] how fast the stored momentum follows the excess
    release: float = 0.6  # [s] how fast it is let go, and the trunk returns upright
    max_angle: float = 0.25  # [rad] the trunk's turn from upright, roll and pitch
    axes: tuple[bool, bool] = (True, False)  # which turns store momentum: roll, pitch


class Hip:
    """The hip strategy's state: stored momentum and trunk angle (heading frame)."""

    def __init__(self, params: HipParams = HipParams()):
        self.params = params
        self.stored = np.zeros(2)  # [N·m·s] S: roll (about the heading's x), pitch (its y)
        self.angle = np.zeros(2)  # [rad] the trunk's turn: roll, pitch
        self._axes = np.array(params.axes, bool)
        self._inertia = np.array(params.inertia, float)

    def update(self, excess: npt.ArrayLike, dt: float) -> np.ndarray:
        """One tick; returns the trunk's turn (roll, pitch) [rad].

        ``excess``: the measured minus the reference angular momentum, heading frame
        (about its x: roll; about its y: pitch) [N·m·s].
        """
        p = self.params
        e = np.where(self._axes, np.asarray(excess, float), 0.0)
        over = deadzone(e, p.deadband)
        self.stored = self.stored + (over / p.follow - self.stored / p.release) * dt
        angle = self.angle + (self.stored / self._inertia - self.angle / p.release) * dt
        stop = np.abs(angle) > p.max_angle
        if np.any(stop):  # the trunk's range is used up: the ground takes the rest
            angle = np.clip(angle, -p.max_angle, p.max_angle)
            self.stored = np.where(stop, 0.0, self.stored)
        self.angle = angle
        return angle

    @property
    def active(self) -> bool:
        """Whether the trunk is off upright or holds momentum (else the IK is upright)."""
        return bool(np.any(self.angle != 0.0) or np.any(self.stored != 0.0))


def deadzone(v: np.ndarray, band: float) -> np.ndarray:
    """``v`` less ``band`` toward zero in each component, and zero inside it."""
    return np.sign(v) * np.maximum(np.abs(v) - band, 0.0)


def to_heading(v: Sequence[float] | np.ndarray, yaw: float) -> np.ndarray:
    """World x, y components into the heading frame (x forward, y left)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1]])


def to_world(v: Sequence[float] | np.ndarray, yaw: float) -> np.ndarray:
    """Heading-frame x, y components into the world frame."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def trunk_excess(measured: npt.ArrayLike, reference: npt.ArrayLike, yaw: float,
                 stance: int | None, held: bool) -> np.ndarray:
    """The angular momentum the trunk may store: measured beyond the reference's, heading frame.

    ``measured - reference`` (world x, y [N·m·s]) turned into the heading frame (roll,
    pitch). In single support (``stance``: the stance side, +1 left / -1 right; None in
    double support) a roll toward the swing foot's side is left to the step, which the
    planner moves out to meet it; storing it too cost pushes toward the swing side in the
    middle and late in single support. Zero while ``held``: after a touch-down the
    reference's momentum jumps to the re-based foothold, which is no motion of the robot's.
    """
    excess = to_heading(np.asarray(measured) - np.asarray(reference), yaw)
    if stance is not None and excess[0] * stance > 0.0:  # a roll toward the swing side
        excess[0] = 0.0
    if held:
        excess[:] = 0.0
    return excess
