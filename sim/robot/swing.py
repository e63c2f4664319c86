"""Swing-foot trajectories: smooth lift-off and touch-down that follow a moving landing target.

Horizontal motion: every control tick, a quintic from the foot's current position,
velocity and acceleration to the landing target with zero velocity and
acceleration, over the time left until the horizontal motion ends. A re-planned
landing (a footstep change) is therefore followed without a jump in the foot's
velocity. The foot lifts during the first ``lift`` fraction of single support
before moving and stays above the ground until ``land``; height follows
``h sin²(pi s)`` over the swing — zero vertical velocity at lift-off and touch-down.

A swing can be re-timed while in the air (:meth:`Swing.retime`, for a re-timed gait
clock): the horizontal quintic simply has another time left (its motion ends at
``move_end`` of the new swing time), and the swing's phase ``s`` (which drives the height)
goes on from where it is, at the rate it has, to 1 at the new touch-down along a monotone
cubic, so the foot's position and velocity do not jump.

Around the stance foot (crossover steps): a swing given ``around`` (the
stance foot and the keep-out box about it) whose foot must get to the other side of
the stance foot, or into the band beside it, goes around in front or behind: in the
stance foot's frame, beside the stance foot it first moves along the foot (by
``cross_first_end`` of the swing) with its lateral target held on the side it is on,
outside the band, until it is clear of the stance sole; ahead of or behind it, it first
moves across with the end of the box held. The whole motion ends by ``cross_end``, while
the foot is still clear of the floor (1.3 cm at 0.85), so that it does not brush the
floor across. A swing that need not cross moves exactly as without ``around``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from pushsim.planner.reach import (  # noqa: F401  (re-exported: the swing's reach)
    SwingLimits,
    Warp,
    _quintic,
    motion_end,
    quintic_demand,
    reachable_box,
    warp,
)


class SwingParams(NamedTuple):
    """Shape of a swing."""

    height: float = 0.06  # [m] apex above the ground
    move_start: float = 0.05  # fraction of single support before the foot moves horizontally
    move_end: float = 0.95  # fraction at which it is above its landing point
    cross_first_end: float = 0.5  # crossing: fraction at which the first motion ends
    cross_end: float = 0.85  # crossing: fraction at which the second ends (off the floor)


class Around(NamedTuple):
    """The stance foot a crossing swing goes around, and the box its ankle keeps out of.

    ``clear_x``, ``clear_y`` [m]: half-lengths of the box, in the stance foot's frame,
    about its ankle (both soles' lengths, both half-widths, plus the clearance).
    ``slack`` [m]: how near ``clear_x`` counts as clear (the motion along the foot ends
    at rest on its target, which a crossover region puts at ``clear_x`` or beyond).
    """

    x: float
    y: float
    yaw: float
    clear_x: float
    clear_y: float
    slack: float = 0.005


def quintic_step(p: np.ndarray, v: np.ndarray, a: np.ndarray, target: np.ndarray,
                 remaining: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Advance (p, v, a) by dt along the quintic reaching ``target`` at rest after ``remaining``."""
    if remaining <= dt:
        return target.copy(), np.zeros_like(v), np.zeros_like(a)
    # Axis by axis in Python floats: the same operations in the same order as on the
    # arrays (so the same bits), without numpy's per-operation cost on 1-3 elements
    # (the LIP model steps this every millisecond).
    s = dt
    pos, vel, acc = [], [], []
    for axis in zip(p.tolist(), v.tolist(), a.tolist(), target.tolist(), strict=True):
        c0, c1, c2, c3, c4, c5 = _quintic(*axis, remaining)
        pos.append(c0 + c1 * s + c2 * s**2 + c3 * s**3 + c4 * s**4 + c5 * s**5)
        vel.append(c1 + 2 * c2 * s + 3 * c3 * s**2 + 4 * c4 * s**3 + 5 * c5 * s**4)
        acc.append(2 * c2 + 6 * c3 * s + 12 * c4 * s**2 + 20 * c5 * s**3)
    return np.array(pos), np.array(vel), np.array(acc)


class Swing:
    """State of one swing: horizontal (x, y, yaw) quintic tracking plus the height profile."""

    def __init__(self, start: np.ndarray, t0: float, t1: float,
                 params: SwingParams = SwingParams(), around: Around | None = None):
        self.around = around
        self.crossing = False  # whether the last step went around the stance foot
        self.went_around = False  # whether any step has: its motion then ends by cross_end
        self.p = np.asarray(start, float).copy()  # x, y, yaw
        self.v = np.zeros(3)
        self.a = np.zeros(3)
        self.t0, self.t1, self.params = t0, t1, params
        self._warp: Warp | None = None  # after a retime: the phase's cubic on [t_r, t1]
        self._start = 0.0  # after a retime: when the horizontal motion starts [s]
        self._ends: dict[float, float] = {}  # after a retime: motion_end per fraction

    def phase(self, t: float) -> tuple[float, float]:
        """The swing's phase s in [0, 1] at t and its rate ds/dt [1/s]."""
        if self._warp is None:
            T = self.t1 - self.t0
            return min(max((t - self.t0) / T, 0.0), 1.0), 1.0 / T
        return self._warp.phase(t)

    def retime(self, t: float, t1: float) -> None:
        """From t on, touch down at ``t1`` instead (t < t1).

        The phase goes on from its value and rate at t, along a monotone cubic, to 1 at t1
        (the foot's height and vertical speed stay continuous;
        :func:`pushsim.planner.reach.warp`). The horizontal motion ends at ``move_end``
        of the new swing time or of the phase, whichever is later
        (:func:`pushsim.planner.reach.motion_end`), so a longer swing has longer to reach
        its landing, and re-plans over the time left (a motion under way goes on).

        Raises:
            ValueError: ``t1`` not after ``t``.
        """
        if not t1 > t:
            raise ValueError(f"a swing re-timed at {t} s must land after it, got {t1} s")
        s_r, rate = self.phase(t)
        start = self.move_window()[0]
        self._warp = warp(t, s_r, rate, t1)
        self.t1 = t1
        self._ends = {}
        if t < start:  # not moving yet: it starts at its fraction of the new swing time
            start = self._time_at(self.params.move_start)
        self._start = start

    def move_window(self) -> tuple[float, float]:
        """When the horizontal motion starts and ends [s] (by cross_end once gone around)."""
        fraction = self.end_fraction()
        if self._warp is None:
            return self._time_at(self.params.move_start), self._time_at(fraction)
        if fraction not in self._ends:  # the phase's bisection, once per re-time
            self._ends[fraction] = motion_end(self.t0, self.t1, fraction, self._warp)
        return self._start, self._ends[fraction]

    def end_fraction(self) -> float:
        """The fraction of the swing by which its horizontal motion ends."""
        return self.params.cross_end if self.went_around else self.params.move_end

    def _time_at(self, fraction: float) -> float:
        """``fraction`` of the swing (as it is timed now) from its start [s]."""
        return self.t0 + fraction * (self.t1 - self.t0)

    def step(self, t: float, target: np.ndarray, dt: float) -> tuple[np.ndarray, float]:
        """Advance to t + dt toward ``target`` (x, y, yaw); returns (x, y, yaw) and height."""
        target = np.asarray(target, float)
        ar = self.around
        self.crossing = ar is not None and _must_cross(ar, self.p, target)
        self.went_around = self.went_around or self.crossing
        move0, move1 = self.move_window()
        if t + dt > move0 and ar is not None and self.crossing:
            self._step_around(ar, t, target, dt, move1)
        elif t + dt > move0:
            self.p, self.v, self.a = quintic_step(self.p, self.v, self.a, target,
                                                  max(move1 - t, 0.0), dt)
        s, _ = self.phase(t + dt)
        z = self.params.height * math.sin(math.pi * s) ** 2
        return self.p.copy(), z

    def _step_around(self, ar: Around, t: float, target: np.ndarray, dt: float,
                     move1: float) -> None:
        """One tick of a crossing swing, in the stance foot's frame (module docstring).

        Beside the stance foot (within the box's length), the foot holds its lateral
        place outside the box and moves along the foot first, on the short window; past
        an end of the box, it holds that end and moves across first.
        """
        origin, rot = _frame(ar)
        r, q = rot @ (self.p[:2] - origin), rot @ (target[:2] - origin)
        v, a = rot @ self.v[:2], rot @ self.a[:2]
        goal = q.copy()
        if abs(r[0]) < ar.clear_x - ar.slack:  # beside it: along first
            first, held = 0, 1
            side = 1.0 if r[1] >= 0.0 else -1.0
            goal[1] = side * max(side * r[1], ar.clear_y)
        else:  # ahead of or behind it: across first
            first, held = 1, 0
            end = 1.0 if r[0] >= 0.0 else -1.0
            goal[0] = end * max(end * q[0], ar.clear_x)
        short, end = self._time_at(self.params.cross_first_end), move1
        out = np.zeros((3, 2))
        for axis, end_t in ((first, short), (held, end)):
            pa, va, aa = quintic_step(r[axis:axis + 1], v[axis:axis + 1], a[axis:axis + 1],
                                      goal[axis:axis + 1], max(end_t - t, 0.0), dt)
            out[:, axis] = pa[0], va[0], aa[0]
        pyaw, vyaw, ayaw = quintic_step(self.p[2:], self.v[2:], self.a[2:], target[2:],
                                        max(end - t, 0.0), dt)
        back = rot.T
        self.p = np.concatenate([origin + back @ out[0], pyaw])
        self.v = np.concatenate([back @ out[1], vyaw])
        self.a = np.concatenate([back @ out[2], ayaw])

    def remaining(self, t: float) -> float:
        """Time [s] the horizontal motion still has from t (all of it before it starts)."""
        move0, move1 = self.move_window()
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


def _frame(ar: Around) -> tuple[np.ndarray, np.ndarray]:
    """Stance-foot frame: its ankle (2,) and the world-to-stance rotation (2, 2)."""
    c, s = math.cos(ar.yaw), math.sin(ar.yaw)
    return np.array([ar.x, ar.y]), np.array([[c, s], [-s, c]])


def _must_cross(ar: Around, p: np.ndarray, target: np.ndarray) -> bool:
    """Whether the straight way from ``p`` to ``target`` passes through the keep-out box."""
    origin, rot = _frame(ar)
    return _segment_hits_box(rot @ (p[:2] - origin), rot @ (target[:2] - origin),
                             ar.clear_x - ar.slack, ar.clear_y - ar.slack)


def _segment_hits_box(r: np.ndarray, q: np.ndarray, cx: float, cy: float) -> bool:
    """Whether the segment r -> q meets the open box |x| < cx, |y| < cy (Liang-Barsky)."""
    d = q - r
    lo, hi = 0.0, 1.0
    for p_i, q_i in ((-d[0], r[0] + cx), (d[0], cx - r[0]), (-d[1], r[1] + cy),
                     (d[1], cy - r[1])):
        if abs(p_i) < 1e-12:
            if q_i <= 0.0:
                return False  # parallel to this edge and outside it
            continue
        u = q_i / p_i
        if p_i < 0.0:
            lo = max(lo, u)
        else:
            hi = min(hi, u)
        if lo >= hi:
            return False
    return True
