"""A landed foot's height: the levelled swing's height let down, and the ground sought.

Two offsets [m] are added to a stance foot's IK height (the floor's, plus the foot force
difference control's lift):

* ``landed``: the height the swing levelling (:mod:`pushsim.stabilizer.level`) left the
  foot at when it touched down, returned to the floor's with time constant ``decay``;
* ``depth``: how far a landed foot that carries nothing is lowered to find the ground.
  A push that rolls the robot away from the landing foot leaves it hanging 5-10 mm above
  the floor through its whole double support, and the other foot then lifts carrying
  most of the weight. While the foot the weight moves onto reads less than
  ``min_load``, it is lowered at ``speed``, at most ``max_depth``; it keeps that depth
  while loaded and returns to the floor's height with ``decay`` once its double support
  is over. Unpushed it never acts.

The foot's IK height is ``lift + landed - depth``.
"""

from __future__ import annotations

from pushsim.planner.gait import LEFT, RIGHT


class GroundSeek:
    """Both feet's ``landed`` and ``depth`` offsets [m] (module docstring)."""

    def __init__(self, speed: float, min_load: float, max_depth: float, decay: float):
        """``speed`` [m/s] (0: no seeking), ``min_load`` [N], ``max_depth`` [m], ``decay`` [s]."""
        self.speed, self.min_load, self.max_depth, self.decay = speed, min_load, max_depth, decay
        self.landed = {LEFT: 0.0, RIGHT: 0.0}
        self.depth = {LEFT: 0.0, RIGHT: 0.0}

    def touch(self, side: int, height: float) -> None:
        """The swing foot's levelled height above its planned one [m], kept at touch-down."""
        self.landed[side] = height

    def stance(self, side: int, receiving: bool, load: float, dt: float) -> None:
        """One tick of a foot on the ground.

        Args:
            side: LEFT or RIGHT.
            receiving: Whether the weight is moving onto this foot (the stance foot of a
                double support, the one that just landed).
            load: Its sensor's vertical force [N].
            dt: Tick [s].
        """
        self.landed[side] *= 1.0 - dt / (self.decay + dt)
        if self.speed <= 0.0:
            return
        if receiving:
            if load < self.min_load:
                self.depth[side] = min(self.depth[side] + self.speed * dt, self.max_depth)
        else:
            self.depth[side] *= 1.0 - dt / (self.decay + dt)
