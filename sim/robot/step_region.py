"""The step region from the robot's own legs: where a landing can be, from the stance foot.

The paper's planner lands the swing foot inside an octagon of 0.4 m about the stance
ankle (``Options.max_reach``), a figure that knows nothing of the robot. Here the region
is the legs' reach at the gait's height, from the model:

* the hips stay at their height in the ``home`` pose (the gait's CoM height is the
  home pose's, and the IK holds it; the pelvis moves with the CoM), ``drop`` above the
  ankles;
* a leg reaches an ankle ``r = sqrt(d² - drop²)`` from under its hip, where ``d`` is the
  hip-to-ankle distance with the knee bent ``KNEE_MIN`` (the IK's margin to the straight,
  singular knee): ``d² = thigh² + shin² + 2 thigh shin cos(KNEE_MIN)``;
* with the pelvis anywhere above, the landing ankle can be anywhere within ``2 r`` of
  the point ``hip spacing`` across from the stance ankle (the swing hip's place when the
  stance hip is over the stance ankle): a disc; the planner's region is the octagon
  inscribed in it (:class:`pushsim.planner.qp.Landing`, ``max_reach = 2 r`` and
  ``center = spacing``), so every landing in it is within the disc;
* the pelvis is not midway at touch-down (after a forward push the CoM lags over the
  stance foot), so the landing is also kept within ``r`` of the swing hip where the CoM
  will be at touch-down (``Options.leg_reach = r``, ``hip_offset = spacing / 2``;
  :class:`pushsim.planner.qp.Legs`).

The hip roll and pitch the region's edge needs stay inside their ranges (a test), and
the IK reaches landings on its edge at the gait's CoM height (tests/test_step_region.py).
IHMC's Atlas, legs 2 % longer than this robot's, plans with at most 0.6 m of step length
and width (``AtlasSteppingParameters``).
"""

from __future__ import annotations

import math
from functools import cache
from typing import NamedTuple

import mujoco

from pushsim.sim.robot.model import home_data, load_model

KNEE_MIN = 0.3  # [rad] the least knee bend the region asks of a leg at its edge


class StepReach(NamedTuple):
    """The legs' geometry and the region it gives [m]."""

    thigh: float  # hip pitch axis to knee axis
    shin: float  # knee axis to ankle axis
    drop: float  # hip axis above the ankle axis, home pose
    spacing: float  # between the two hips' axes, across
    reach: float  # one leg: ankle from under its hip, knee at KNEE_MIN

    @property
    def max_reach(self) -> float:
        """The region's circumradius: both legs' reach [m]."""
        return 2.0 * self.reach

    @property
    def center(self) -> float:
        """The region's centre across from the stance ankle: the hips' spacing [m]."""
        return self.spacing


@cache
def step_reach(knee_min: float = KNEE_MIN) -> StepReach:
    """The robot's :class:`StepReach` from its model (left leg; the legs are mirrors)."""
    model = load_model(scene=False)
    data = home_data(model)

    def anchor(name: str):
        return data.xanchor[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)].copy()

    hip, knee, ankle = (anchor(f"left_{j}") for j in ("hip_pitch", "knee", "ankle_pitch"))
    thigh = float(math.dist(hip, knee))
    shin = float(math.dist(knee, ankle))
    drop = float(hip[2] - ankle[2])
    spacing = float(anchor("left_hip_pitch")[1] - anchor("right_hip_pitch")[1])
    d2 = thigh * thigh + shin * shin + 2.0 * thigh * shin * math.cos(knee_min)
    return StepReach(thigh, shin, drop, spacing, math.sqrt(d2 - drop * drop))
