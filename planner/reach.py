"""How far a swing foot can still go: the horizontal quintic's reach within the leg's limits.

The swing's horizontal motion (``pushsim.sim.robot.swing``) is, every tick, the quintic from its
state (p, v, a) to the landing target at rest after the time left. These are its pure
functions, in planner types, so that the planner can bound a landing for a swing time
of its own choosing (a re-timed step) as well as the controller for the time it has.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from pushsim.planner import libm


class Warp(NamedTuple):
    """A swing's phase after a re-time at ``t_r``: a cubic from (s_r, slope m0) to (1, m1) at t1.

    ``s`` in [0, 1] drives the swing's height (``pushsim.sim.robot.swing.Swing.retime``). Made by
    :func:`warp`, the cubic is monotone (Fritsch-Carlson), so the phase never goes back.
    """

    t_r: float
    s_r: float
    m0: float
    m1: float
    t1: float

    def phase(self, t: float) -> tuple[float, float]:
        """The phase at t (t >= t_r) and its rate [1/s]."""
        h = self.t1 - self.t_r
        if t >= self.t1:
            return 1.0, self.m1
        u = max(t - self.t_r, 0.0) / h  # cubic Hermite from (s_r, m0) to (1, m1)
        h00, h10, h01, h11 = (2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u,
                              -2 * u**3 + 3 * u**2, u**3 - u**2)
        d00, d10, d01, d11 = (6 * u**2 - 6 * u, 3 * u**2 - 4 * u + 1, -6 * u**2 + 6 * u,
                              3 * u**2 - 2 * u)
        s = h00 * self.s_r + h10 * h * self.m0 + h01 + h11 * h * self.m1
        rate = (d00 * self.s_r + d01) / h + d10 * self.m0 + d11 * self.m1
        return min(max(s, 0.0), 1.0), rate

    def time_of(self, s: float) -> float:
        """When the phase reaches s [s] (bisection; t_r if it is there already)."""
        lo, hi = self.t_r, self.t1
        if self.s_r >= s:
            return lo
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.phase(mid)[0] < s else (lo, mid)
        return hi


def motion_end(t0: float, t1: float, fraction: float, w: Warp | None) -> float:
    """When a swing from t0 to t1 ends its horizontal motion, at ``fraction`` of it [s].

    Re-timed (``w``), the later of that fraction of the new swing time and of the phase:
    a swing lengthened late keeps moving into its longer time (the phase, already near its
    end, would stop it soon), one shortened early keeps the phase's later end (a phase that
    starts slow reaches the fraction nearer the touch-down).
    """
    linear = t0 + fraction * (t1 - t0)
    return linear if w is None else max(linear, w.time_of(fraction))


def warp(t: float, s: float, rate: float, t1: float) -> Warp:
    """The phase of a swing at phase s, going at ``rate``, re-timed at t to end at t1 > t.

    The end slope is the mean slope left; the start slope is the rate it has, clamped to 3x
    the mean (Fritsch-Carlson: the cubic stays monotone).
    """
    mean = (1.0 - s) / (t1 - t)
    return Warp(t, s, min(rate, 3.0 * mean), mean, t1)


class SwingLimits(NamedTuple):
    """What the leg can do with its foot, from the robot model (a test recomputes them).

    ``max_speed``: the IK's joint speed limit (8 rad/s) at the hip pitch, times the
    hip-to-sole distance at the home pose (0.82 m). ``max_acc``: the hip pitch's torque
    limit (300 N·m) over the leg's inertia about that axis (2.82 kg·m², 13.5 kg), times
    the same lever, gravity and the other joints aside. Both are upper bounds of one
    joint's reach: a landing that needs more cannot be made.
    """

    max_speed: float = 6.56  # [m/s]
    max_acc: float = 87.4  # [m/s²]


def _quintic(p: np.ndarray, v: np.ndarray, a: np.ndarray, target: np.ndarray,
             T: float | np.ndarray):
    """Coefficients c0..c5 of the quintic from (p, v, a) to ``target`` at rest after T.

    On arrays (one axis per element) or on one axis's floats, with the same bits.
    """
    # p(s) = c0 + c1 s + c2 s^2 + c3 s^3 + c4 s^4 + c5 s^5 with end conditions at T
    c0, c1, c2 = p, v, a / 2.0
    # the powers by libm's pow on floats (Python's **) and on arrays alike (planner.libm)
    T2, T3, T4, T5 = ((T**k for k in (2, 3, 4, 5)) if isinstance(T, float)
                      else (libm.power(T, k) for k in (2, 3, 4, 5)))
    d = target - (c0 + c1 * T + c2 * T2)
    dv = -(c1 + 2 * c2 * T)
    da = -(2 * c2)
    c3 = (10 * d - 4 * dv * T + 0.5 * da * T2) / T3
    c4 = (-15 * d + 7 * dv * T - da * T2) / T4
    c5 = (6 * d - 3 * dv * T + 0.5 * da * T2) / T5
    return c0, c1, c2, c3, c4, c5


def _grid(stop: float, samples: int) -> np.ndarray:
    """``np.linspace(0.0, stop, samples + 1)``, to the bit, without its per-call cost.

    numpy's own steps: ``arange(samples + 1) * (stop / samples) + 0.0``, the last set to
    ``stop`` (for ``stop / samples`` not zero, as here: a swing with time left).
    """
    y = np.arange(samples + 1, dtype=float) * (stop / samples)
    y += 0.0
    y[-1] = stop
    return y


_UNIT_TARGETS = np.array([[0.0, 0.0], [1.0, 1.0]])  # reachable_box's two probe targets


def _rates(coefficients: tuple, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration of the quintic ``coefficients`` at times ``s``."""
    _, c1, c2, c3, c4, c5 = coefficients
    s2, s3, s4 = s**2, libm.power(s, 3), libm.power(s, 4)  # libm: the same bits on any machine
    vel = c1 + 2 * c2 * s + 3 * c3 * s2 + 4 * c4 * s3 + 5 * c5 * s4
    acc = 2 * c2 + 6 * c3 * s + 12 * c4 * s2 + 20 * c5 * s3
    return vel, acc


def quintic_demand(p: np.ndarray, v: np.ndarray, a: np.ndarray, target: np.ndarray,
                   remaining: float, samples: int = 24) -> tuple[float, float]:
    """Peak speed [m/s] and acceleration [m/s²] of the horizontal quintic still to go, per axis.

    ``p, v, a`` and ``target`` are (x, y) (yaw is left out); sampled at ``samples``
    instants over ``remaining``. Each figure is the larger of the two axes' peaks, as
    :class:`SwingLimits` bounds each axis (the hip's pitch and roll joints drive x and y)
    and :func:`reachable_box` keeps each inside it: a diagonal landing at the box's
    corner needs the limit on both axes, not sqrt(2) times it. With no time left, a
    target not yet reached needs infinite acceleration.
    """
    p, v, a, target = (np.asarray(x, float)[:2] for x in (p, v, a, target))
    if remaining <= 1e-9:
        off = float(np.linalg.norm(target - p)) > 1e-6
        return (math.inf, math.inf) if off else (float(np.abs(v).max()),
                                                 float(np.abs(a).max()))
    vel, acc = _rates(_quintic(p, v, a, target, remaining),
                      np.linspace(0.0, remaining, samples)[:, None])
    return float(np.abs(vel).max()), float(np.abs(acc).max())


def quintic_demands(p: np.ndarray, v: np.ndarray, a: np.ndarray, target: np.ndarray,
                    remaining: np.ndarray, samples: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """:func:`quintic_demand` of m swings at once, to the bit.

    ``p, v, a, target``: (m, 2); ``remaining``: (m,). The same element-wise operations in
    the same order as m calls, without their per-call cost.
    """
    p, v, a, target = (np.asarray(x, float)[:, :2] for x in (p, v, a, target))
    remaining = np.asarray(remaining, float)
    speed, acc = np.empty(len(remaining)), np.empty(len(remaining))
    done = remaining <= 1e-9
    off = np.linalg.norm(target - p, axis=1) > 1e-6
    speed[done] = np.where(off[done], math.inf, np.abs(v[done]).max(axis=1, initial=0.0))
    acc[done] = np.where(off[done], math.inf, np.abs(a[done]).max(axis=1, initial=0.0))
    go = ~done
    if np.any(go):
        T = remaining[go][:, None]
        c = _quintic(p[go], v[go], a[go], target[go], T)
        s = np.linspace(0.0, remaining[go], samples, axis=1)[:, :, None]  # (m, samples, 1)
        vel, ac = _rates(tuple(x[:, None, :] for x in c), s)
        speed[go], acc[go] = np.abs(vel).max(axis=(1, 2)), np.abs(ac).max(axis=(1, 2))
    return speed, acc


def reachable_box(p: np.ndarray, v: np.ndarray, a: np.ndarray, remaining: float,
                  limits: SwingLimits = SwingLimits(), samples: int = 24
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Landing points (x, y) the horizontal quintic from (p, v, a) reaches within the limits.

    The quintic is linear in its target, so each axis's speed and acceleration at each
    sampled instant is ``k(s) B + c(s)`` in the target B: every ``|.| <= limit`` bounds B
    to an interval, and their intersection is the axis's reachable interval (per axis,
    as the hip's pitch and roll joints drive x and y). With no time left: the foot where
    it is. Returns (lo, hi), (2,) each; lo > hi on an axis the motion cannot keep.
    """
    p, v, a = (np.asarray(x, float)[:2] for x in (p, v, a))
    if remaining <= 1e-9:
        return p.copy(), p.copy()
    # targets 0 and 1 at once (rows), speed and acceleration at once (first axis): the
    # same element-wise operations as one call per target and per limit, the same bits
    s = _grid(remaining, samples)[1:, None, None]
    rates = np.stack(_rates(_quintic(p, v, a, _UNIT_TARGETS, remaining), s))  # (2, n, 2, 2)
    v0, k1 = rates[:, :, 0], rates[:, :, 1]
    limit = np.array([limits.max_speed, limits.max_acc])[:, None, None]
    k = k1 - v0  # d(speed or acceleration)/d(target), per limit, sample and axis
    ok = np.abs(k) > 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        b1 = np.where(ok, (limit - v0) / k, np.inf)
        b2 = np.where(ok, (-limit - v0) / k, -np.inf)
    upper = np.where(k > 0, b1, np.where(ok, b2, np.inf))
    lower = np.where(k > 0, b2, np.where(ok, b1, -np.inf))
    # a sample with k = 0 whose offset alone breaks the limit: nothing is reachable
    bad = ~ok & (np.abs(v0) > limit)
    upper = np.where(bad, -np.inf, upper)
    lower = np.where(bad, np.inf, lower)
    hi, lo = upper.min(axis=(0, 1)), lower.max(axis=(0, 1))
    return lo, hi
