"""Swing-foot trajectories: smooth lift-off and touch-down that follow a moving landing target.

Horizontal motion: every control tick, a quintic from the foot's current position,
velocity and acceleration to the landing target with zero velocity and
acceleration, over the time left until the horizontal motion ends. A re-planned
landing (a footstep change) is therefore followed without a jump in the foot's
velocity. The foot lifts during the first ``lift`` fraction of single support
before moving and stays above the ground until ``land``; height follows
``h sin²(pi s)`` over the swing — zero vertical velocity at lift-off and touch-down.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class SwingParams(NamedTuple):
    """Shape of a swing."""

    height: float = 0.06  # [m] apex above the ground
    move_start: float = 0.05  # fraction of single support before the foot moves horizontally
    move_end: float = 0.95  # fraction at which it is above its landing point


def quintic_step(p: np.ndarray, v: np.ndarray, a: np.ndarray, target: np.ndarray,
                 remaining: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Advance (p, v, a) by dt along the quintic reaching ``target`` at rest after ``remaining``."""
    if remaining <= dt:
        return target.copy(), np.zeros_like(v), np.zeros_like(a)
    T = remaining
    # p(s) = c0 + c1 s + c2 s^2 + c3 s^3 + c4 s^4 + c5 s^5 with end conditions at T
    c0, c1, c2 = p, v, a / 2.0
    d = target - (c0 + c1 * T + c2 * T**2)
    dv = -(c1 + 2 * c2 * T)
    da = -(2 * c2)
    c3 = (10 * d - 4 * dv * T + 0.5 * da * T**2) / T**3
    c4 = (-15 * d + 7 * dv * T - da * T**2) / T**4
    c5 = (6 * d - 3 * dv * T + 0.5 * da * T**2) / T**5
    s = dt
    pos = c0 + c1 * s + c2 * s**2 + c3 * s**3 + c4 * s**4 + c5 * s**5
    vel = c1 + 2 * c2 * s + 3 * c3 * s**2 + 4 * c4 * s**3 + 5 * c5 * s**4
    acc = 2 * c2 + 6 * c3 * s + 12 * c4 * s**2 + 20 * c5 * s**3
    return pos, vel, acc


class Swing:
    """State of one swing: horizontal (x, y, yaw) quintic tracking plus the height profile."""

    def __init__(self, start: np.ndarray, t0: float, t1: float,
                 params: SwingParams = SwingParams()):
        self.p = np.asarray(start, float).copy()  # x, y, yaw
        self.v = np.zeros(3)
        self.a = np.zeros(3)
        self.t0, self.t1, self.params = t0, t1, params

    def step(self, t: float, target: np.ndarray, dt: float) -> tuple[np.ndarray, float]:
        """Advance to t + dt toward ``target`` (x, y, yaw); returns (x, y, yaw) and height."""
        T = self.t1 - self.t0
        s = (t + dt - self.t0) / T
        move0, move1 = self.t0 + self.params.move_start * T, self.t0 + self.params.move_end * T
        if t + dt > move0:
            self.p, self.v, self.a = quintic_step(self.p, self.v, self.a, np.asarray(target, float),
                                                  max(move1 - t, 0.0), dt)
        z = self.params.height * math.sin(math.pi * min(max(s, 0.0), 1.0)) ** 2
        return self.p.copy(), z
