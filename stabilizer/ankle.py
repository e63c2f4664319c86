"""Ankle damping control: tilt a loaded foot until its measured CoP follows the desired one.

With stiff position-servoed ankles the contact ZMP is dictated by the dynamics, so
the modified ZMP of (36)-(37) is realized by changing the feet's reference poses
(the architecture page, "How position-controlled humanoids walk"). Per foot and per
axis of the foot's own frame:

    theta' = f_z (p_des - p_meas) / D - theta / T,   |theta| <= max_tilt,

pitch from the x error and roll from the y error, each with the sign that presses
the sole down on the side the CoP must move to (a positive pitch, toes down, moves
the CoP forward; a negative roll, the left edge down, moves it left).

* ``D`` [N·m·s/rad], the damping: a CoP error of 1 cm under the full 85 kg
  (8.3 N·m of ankle torque) tilts the foot at 8.3 / D rad/s, 3.2 deg/s with the
  whole-body default D = 150 (``pushsim.sim.robot.controller.WholeBodyParams``).
  Halving D doubles that rate for the same error.
* ``T`` [s], the recovery: an unloaded or released foot returns toward flat with
  this time constant; with 0.3 s, a tilt left at lift-off is down to 19 % after a
  0.5 s swing.
* ``max_tilt``: 8 degrees per axis, a bound on what a bad CoP reading can do to the
  foot.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from pushsim.planner.gait import LEFT, RIGHT


class FootWrench(NamedTuple):
    """A foot's measured contact, world frame (what the F/T sensor tells the stabilizer)."""

    force_z: float  # [N] vertical ground reaction (>= 0 when loaded)
    cop: np.ndarray  # [m] (2,) centre of pressure (the ankle's ground point when unloaded)
    loaded: bool


class FootCompliance:
    """Ankle damping control of both feet (module docstring); tilts are (roll, pitch) [rad].

    Args:
        damping: D [N·m·s/rad].
        recover: T [s].
        max_tilt: Tilt limit per axis [rad].

    Raises:
        ValueError: A non-positive damping, recovery time or tilt limit.
    """

    def __init__(self, damping: float = 150.0, recover: float = 0.3,
                 max_tilt: float = math.radians(8.0)):
        for name, value in (("damping", damping), ("recover", recover), ("max_tilt", max_tilt)):
            if not value > 0:
                raise ValueError(f"{name} must be > 0 (got {value})")
        self.damping, self.recover, self.max_tilt = damping, recover, max_tilt
        self.tilt = {LEFT: np.zeros(2), RIGHT: np.zeros(2)}  # (roll, pitch) [rad]

    def update(self, side: int, wrench: FootWrench, p_des: np.ndarray | None, dt: float,
               yaw: float = 0.0) -> np.ndarray:
        """Advance one foot's tilt by dt toward CoP ``p_des`` (None: relax); (roll, pitch).

        Args:
            side: ``LEFT`` or ``RIGHT``.
            wrench: The foot's measured contact; an unloaded foot only relaxes.
            p_des: Desired CoP, world frame [m], or None to return to flat.
            dt: Time step [s].
            yaw: The foot's heading [rad]: roll and pitch are about the foot's own
                axes, so the world-frame CoP error is first turned into its frame.
        """
        th = self.tilt[side]
        rate = -th / self.recover
        if p_des is not None and wrench.loaded:
            c, s = math.cos(yaw), math.sin(yaw)
            e = p_des - wrench.cop
            err = np.array([c * e[0] + s * e[1], -s * e[0] + c * e[1]])
            rate = rate + wrench.force_z * np.array([-err[1], err[0]]) / self.damping
        new, lim = th + rate * dt, self.max_tilt  # np.clip's values, without its call cost
        self.tilt[side] = np.array([min(max(float(new[0]), -lim), lim),
                                    min(max(float(new[1]), -lim), lim)])
        return self.tilt[side]
