"""Swing-foot trajectories: smooth lift-off and touch-down that follow a moving landing target.

Horizontal motion: every control tick, a quintic from the foot's current position,
velocity and acceleration to the landing target with zero velocity and
acceleration, over the time left until the horizontal motion ends. A re-planned
landing (a footstep change) is therefore followed without a jump in the foot's
velocity. The foot lifts during the first ``lift`` fraction of single support
before moving and stays above the ground until ``land``; height follows
``h sin²(pi s)`` over the swing — zero vertical velocity at lift-off and touch-down.

A swing can be re-timed while in the air (:meth:`Swing.retime`, for a re-timed gait
clock): the horizontal quintic simply has another time left, and the swing's phase ``s``
(which drives the height) goes on from where it is, at the rate it has, to 1 at the new
touch-down along a monotone cubic, so the foot's position and velocity do not jump.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from pushsim.planner.reach import (  # noqa: F401  (re-exported: the swing's reach)
    SwingLimits,
    _quintic,
    quintic_demand,
    reachable_box,
)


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
    c0, c1, c2, c3, c4, c5 = _quintic(p, v, a, target, remaining)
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
        # after a retime: (t_r, s_r, rate_r, rate_1), the cubic s(t) on [t_r, t1]
        self._warp: tuple[float, float, float, float] | None = None
        self._window = (0.0, 0.0)

    def phase(self, t: float) -> tuple[float, float]:
        """The swing's phase s in [0, 1] at t and its rate ds/dt [1/s]."""
        if self._warp is None:
            T = self.t1 - self.t0
            return min(max((t - self.t0) / T, 0.0), 1.0), 1.0 / T
        t_r, s_r, m0, m1 = self._warp
        h = self.t1 - t_r
        if t >= self.t1:
            return 1.0, m1
        u = max(t - t_r, 0.0) / h  # cubic Hermite from (s_r, m0) to (1, m1)
        h00, h10, h01, h11 = (2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u,
                              -2 * u**3 + 3 * u**2, u**3 - u**2)
        d00, d10, d01, d11 = (6 * u**2 - 6 * u, 3 * u**2 - 4 * u + 1, -6 * u**2 + 6 * u,
                              3 * u**2 - 2 * u)
        s = h00 * s_r + h10 * h * m0 + h01 + h11 * h * m1
        rate = (d00 * s_r + d01) / h + d10 * m0 + d11 * m1
        return min(max(s, 0.0), 1.0), rate

    def retime(self, t: float, t1: float) -> None:
        """From t on, touch down at ``t1`` instead (t < t1).

        The phase goes on from its value and rate at t, along a monotone cubic, to 1 at t1
        (the foot's height and vertical speed stay continuous); the horizontal motion
        re-plans over the new time left.

        Raises:
            ValueError: ``t1`` not after ``t``.
        """
        if not t1 > t:
            raise ValueError(f"a swing re-timed at {t} s must land after it, got {t1} s")
        s_r, m0 = self.phase(t)
        mean = (1.0 - s_r) / (t1 - t)
        # Fritsch-Carlson: end slopes within 3x the mean slope keep the cubic monotone
        m0 = min(m0, 3.0 * mean)
        self._warp = (t, s_r, m0, mean)
        self.t1 = t1
        self._window = (self._time_of(self.params.move_start),
                        self._time_of(self.params.move_end))

    def _move_window(self) -> tuple[float, float]:
        """When the horizontal motion starts and ends [s]."""
        if self._warp is None:
            T = self.t1 - self.t0
            return self.t0 + self.params.move_start * T, self.t0 + self.params.move_end * T
        return self._window  # re-timed: the same fractions of the phase s (retime)

    def _time_of(self, s: float) -> float:
        """The time the phase reaches s (bisection on the monotone cubic)."""
        lo, hi = self._warp[0], self.t1
        if self.phase(lo)[0] >= s:
            return self.t0 + s * (lo - self.t0) / max(self.phase(lo)[0], 1e-12)
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.phase(mid)[0] < s else (lo, mid)
        return hi

    def step(self, t: float, target: np.ndarray, dt: float) -> tuple[np.ndarray, float]:
        """Advance to t + dt toward ``target`` (x, y, yaw); returns (x, y, yaw) and height."""
        move0, move1 = self._move_window()
        if t + dt > move0:
            self.p, self.v, self.a = quintic_step(self.p, self.v, self.a, np.asarray(target, float),
                                                  max(move1 - t, 0.0), dt)
        s, _ = self.phase(t + dt)
        z = self.params.height * math.sin(math.pi * s) ** 2
        return self.p.copy(), z

    def remaining(self, t: float) -> float:
        """Time [s] the horizontal motion still has from t (all of it before it starts)."""
        move0, move1 = self._move_window()
        return max(move1 - max(t, move0), 0.0)

    def reachable(self, t: float, target: np.ndarray,
                  limits: SwingLimits = SwingLimits()) -> tuple[np.ndarray, np.ndarray]:
        """The landing box (x, y) this swing can still make from t (:func:`reachable_box`).

        Widened to hold ``target`` if the motion toward it already breaks the limits.
        """
        lo, hi = reachable_box(self.p, self.v, self.a, self.remaining(t), limits)
        tgt = np.asarray(target, float)[:2]
        return np.minimum(lo, tgt), np.maximum(hi, tgt)

    def demand(self, t: float, target: np.ndarray) -> tuple[float, float]:
        """Peak foot speed and acceleration the horizontal motion still needs from t."""
        return quintic_demand(self.p, self.v, self.a, target, self.remaining(t))
