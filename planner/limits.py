"""Physical push limits of the LIP: forward at the start of single support, and any cell.

The yardstick for capability figures (the docs' capability page tabulates these
formulas at the robot's CoM height). A forward impulse J moves the DCM by
``J / (m omega)``; walking in place its nominal x is at the stance ankle when single
support starts. With the ZMP held at the toe (``front`` ahead of the ankle) the DCM's
lead over the toe, d, grows as ``d e^(omega t)``:

* no step (ankle/ZMP only): captured iff ``d <= 0``:  ``J = m omega front``;
* one step of length L at the end of single support (t_ss), the ZMP then at the
  new toe: ``d e^(omega t_ss) <= L``;
* a step of L every step time T from then on (fixed timing):
  ``d e^(omega t_ss) <= L (1 + e^(-omega T) + e^(-2 omega T) + ...) = L / (1 - e^(-omega T))``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from pushsim.planner import libm
from pushsim.planner.gait import LEFT, RIGHT, Phase, Timing
from pushsim.planner.support import Foot, Sole, distance_outside, hull_vertices, polygon


class Limits(NamedTuple):
    """Largest survivable impulses [N·s] by strategy."""

    no_step: float
    one_step: float
    steps: float

    def delta_v(self, mass: float) -> tuple[float, float, float]:
        """The same as CoM velocity changes [m/s]."""
        return self.no_step / mass, self.one_step / mass, self.steps / mass


def forward_push_limits(mass: float, omega: float, front: float, step: float,
                        single_support: float, step_time: float) -> Limits:
    """The three limits of the module docstring.

    Args:
        mass: Robot mass [kg].
        omega: LIP natural frequency [1/s].
        front: Sole front edge ahead of the ankle [m].
        step: Largest forward step L [m].
        single_support: Single-support time t_ss [s].
        step_time: Step time T [s].
    """
    k = mass * omega
    lead = step * math.exp(-omega * single_support)
    return Limits(k * front, k * (front + lead),
                  k * (front + lead / (1.0 - math.exp(-omega * step_time))))


def half_sine_factor(duration: float, omega: float) -> float:
    """How much of a half-sine impulse of this duration reaches the DCM, relative to a kick.

    A force F(s) from the push start moves the DCM (seen from the push start) by
    ``int F(s) e^(-omega s) ds / (m omega)``; for ``F = F0 sin(pi s / D)`` that is
    ``a (1 + e^(-omega D)) / (a² + omega²)`` per unit peak with ``a = pi / D``,
    against ``2 D / pi`` for the impulse itself. Divide the limits by it to get
    the impulse of such a push that just reaches them (0.92 for 50 ms, omega 3.36).
    """
    a = math.pi / duration
    return a * (1.0 + math.exp(-omega * duration)) / (a * a + omega * omega) / (2.0 * duration
                                                                               / math.pi)


def constant_factor(duration: float, omega: float) -> float:
    """:func:`half_sine_factor` for a constant force of this duration (IHMC's pushes).

    For ``F = F0`` on ``[0, D)`` the DCM moves by ``F0 (1 - e^(-omega D)) / (m omega^2)``,
    against ``F0 D / (m omega)`` for a kick of the same impulse: the factor is ``(1 -
    e^(-omega D)) / (omega D)`` (0.92 for 50 ms at omega 3.36, 0.50 for 0.4 s).
    """
    x = omega * duration
    return -math.expm1(-x) / x


def push_factor(duration: float, omega: float, profile: str = "half_sine") -> float:
    """The factor of a push's profile: :func:`half_sine_factor` or :func:`constant_factor`."""
    if profile == "constant":
        return constant_factor(duration, omega)
    return half_sine_factor(duration, omega)


# --- any direction, any phase: the capture region --------------------------------------
#
# With the ZMP p(s) anywhere in the support polygon P(s) of the gait (fixed timing), the
# DCM stays bounded iff it equals  omega * int_0^inf e^(-omega s) p(s) ds  (planner.cyclic), so
# the DCMs that can be captured form the weighted Minkowski sum
#
#     C = sum_i (e^(-omega t0_i) - e^(-omega t1_i)) P_i        (supports i, times from now)
#
# A footstep change d_j of landing j that moves it and every later foothold (what the
# planner's change does) adds e^(-omega t_j) d_j; when each landing may change within its
# region relative to the previous one, the changes are independent (landing_j -
# landing_(j-1) = nominal step + d_j), so  C_steps = C + sum_j e^(-omega t_j) D_j.  A kick J
# along u moves the DCM by J u / (m omega): the largest J keeps xi0 + J u / (m omega) in C.


class Support(NamedTuple):
    """The support polygon over [t0, t1) from the push [s] (CCW vertices [m])."""

    t0: float
    t1: float
    polygon: np.ndarray


class StepChange(NamedTuple):
    """The region of a landing's change d [m] (CCW vertices), landing at t [s] from the push."""

    t: float
    region: np.ndarray


def minkowski(*polygons: npt.ArrayLike) -> np.ndarray:
    """CCW vertices of the Minkowski sum of convex polygons (CCW vertices each).

    The sum's boundary is all the polygons' edges in the order of their angles, from the
    sum of their lowest vertices: one sort for any number of polygons (the capture region
    sums ~30 every 0.1 s of a run) instead of the hull of all sums of vertices. The same
    polygon as that hull, to rounding (1e-9 m); parallel edges merge. A point or a
    segment is a polygon too; vertices that are not convex and CCW are taken by their hull.
    """
    start, edges, angles = np.zeros(2), [], []
    for given in polygons:
        p = np.atleast_2d(np.asarray(given, float))
        for attempt in range(2):
            e = np.concatenate((p[1:], p[:1])) - p
            angle = libm.arctan2(e[:, 1], e[:, 0])  # to [0, 2 pi); within 1e-9 below 0 is 0
            angle = np.where(angle < -1e-9, angle + 2.0 * math.pi, angle)
            first = int(np.argmin(angle))  # the walk starts at the tail of this edge
            ring, e, angle = (np.concatenate((x[first:], x[:first])) for x in (p, e, angle))
            if len(p) < 3 or np.all(np.diff(angle) >= -1e-12) or attempt:
                break
            p = hull_vertices(p)  # not convex and counter-clockwise: its hull
        start = start + ring[0]
        edges.append(e)
        angles.append(angle)
    e, angle = np.concatenate(edges), np.concatenate(angles)
    order = np.argsort(angle, kind="stable")
    e, angle = e[order], angle[order]
    group = np.concatenate(([0], np.cumsum(np.diff(angle) > 1e-9)))  # parallel edges merge
    merged = np.zeros((group[-1] + 1, 2))
    np.add.at(merged, group, e)
    merged = merged[np.hypot(merged[:, 0], merged[:, 1]) > 1e-12]
    if len(merged) == 0:
        return start[None, :]
    return np.vstack([np.zeros((1, 2)), np.cumsum(merged, axis=0)[:-1]]) + start


def capture_region(omega: float, supports: Sequence[Support],
                   changes: Sequence[StepChange] = ()) -> np.ndarray:
    """The DCMs that can be captured now (module notes), CCW vertices [m].

    Args:
        omega: LIP natural frequency [1/s].
        supports: Consecutive supports from now on (the last may end at inf; a
            truncated horizon leaves out weight e^(-omega t1) of the last).
        changes: Footstep changes the strategy may make.
    """
    scaled = [(math.exp(-omega * s.t0) - (0.0 if math.isinf(s.t1) else
                                          math.exp(-omega * s.t1))) * np.asarray(s.polygon, float)
              for s in supports]
    scaled += [math.exp(-omega * c.t) * np.asarray(c.region, float) for c in changes]
    return minkowski(*scaled) if scaled else np.zeros((1, 2))


def ray_exit(origin: npt.ArrayLike, direction: npt.ArrayLike, polygon: npt.ArrayLike) -> float:
    """How far [m] from ``origin`` along unit ``direction`` the convex ``polygon`` extends.

    0 when the origin is outside it.
    """
    o, u, ring = np.asarray(origin, float), np.asarray(direction, float), np.asarray(polygon)
    reach = math.inf
    for a, b in zip(ring, np.concatenate((ring[1:], ring[:1])), strict=True):
        n = np.array([b[1] - a[1], a[0] - b[0]])  # outward normal of a CCW edge
        n /= np.linalg.norm(n)
        slack = float(n @ (a - o))
        if slack < -1e-12:
            return 0.0
        rate = float(n @ u)
        if rate > 1e-12:
            reach = min(reach, slack / rate)
    return reach


def push_bounds(mass: float, omega: float, xi0: npt.ArrayLike, direction: npt.ArrayLike,
                supports: Sequence[Support], changes: Sequence[StepChange] = ()) -> Limits:
    """The largest kicks [N·s] along ``direction`` a LIP at DCM ``xi0`` can capture.

    ``no_step``: footholds as planned (the ZMP only); ``one_step``: the first change of
    ``changes`` too; ``steps``: all of them.
    """
    k = mass * omega
    return Limits(*(k * ray_exit(xi0, direction, capture_region(omega, supports, ch))
                    for ch in ((), tuple(changes[:1]), tuple(changes))))


@functools.lru_cache(maxsize=64)
def _step_band(side: int, max_reach: float, min_lateral: float, center: float = 0.0
               ) -> np.ndarray:
    """:func:`step_region`'s polygon in the stance foot's frame, read-only.

    Cached: the fall analysis asks for it ten times a simulated second.
    """
    mid = np.array([0.0, side * center])
    octagon = [mid + max_reach * np.array([math.cos(a), math.sin(a)])
               for a in (math.pi / 8 + k * math.pi / 4 for k in range(8))]
    lo, hi = min_lateral, max_reach + center
    pts = [q for q in octagon if lo - 1e-12 <= side * q[1] <= hi + 1e-12]
    ring = hull_vertices(np.array(octagon))
    # edges across the band
    for a, b in zip(ring, np.concatenate((ring[1:], ring[:1])), strict=True):
        for y in (side * lo, side * hi):
            if (a[1] - y) * (b[1] - y) < 0.0:
                pts.append(a + (y - a[1]) / (b[1] - a[1]) * (b - a))
    local = hull_vertices(np.array(pts))
    local.flags.writeable = False
    return local


def step_region(stance: Foot, side: int, nominal: Foot, max_reach: float = 0.4,
                min_lateral: float = 0.16, center: float = 0.0) -> np.ndarray:
    """The changes d [m] (CCW vertices) of a landing that the planner's QP allows.

    The landing must lie in the octagon of circumradius ``max_reach`` about the point
    ``center`` across from the stance ankle toward the landing foot's side (0: about the
    ankle, the paper's region) and on its own side of the stance foot, from
    ``min_lateral`` across (no crossing; :func:`pushsim.planner.qp._landing_rows`), in the
    stance foot's frame.
    """
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    rot = np.array([[c, -s], [s, c]])
    local = _step_band(side, max_reach, min_lateral, center)
    rel = rot.T @ (nominal.xy - stance.xy)
    return (rot @ (local - rel).T).T


def gait_pieces(timing: Timing, t: float, feet: dict[int, Foot], sole: Sole = Sole(),
                max_reach: float = 0.4, min_lateral: float = 0.16, horizon: float = 8.0,
                center: float = 0.0) -> tuple[list[Support], list[StepChange]]:
    """The supports and the landings' change regions of the gait from time t.

    The supports and the nominal landings follow ``timing`` from ``feet`` (the footholds
    at t) for ``horizon`` seconds (e^(-omega horizon) of the weight is left out); each
    landing may change within :func:`step_region` of its stance foot. Standing phases
    count as double support.
    """
    feet = dict(feet)
    supports, changes = [], []
    ph: Phase | None = timing.phase_at(t)
    while ph is not None and ph.t0 - t < horizon:
        if ph.kind == "ss":
            poly = polygon((feet[ph.stance],), sole)
        else:
            poly = polygon((feet[LEFT], feet[RIGHT]), sole)
        supports.append(Support(max(ph.t0, t) - t, ph.t1 - t, poly))
        if ph.kind == "ss" and math.isfinite(ph.t1):
            side = timing.swing(ph.step)
            stance = feet[-side]
            nominal = timing.landing(ph.step, stance)
            changes.append(StepChange(ph.t1 - t, step_region(stance, side, nominal, max_reach,
                                                             min_lateral, center)))
            feet[side] = nominal
        ph = timing.next_phase(ph)
    return supports, changes


def capture_distance(omega: float, timing: Timing, t: float, feet: dict[int, Foot],
                     xi: npt.ArrayLike, sole: Sole = Sole(), max_reach: float = 0.4,
                     min_lateral: float = 0.16, center: float = 0.0) -> float:
    """How far [m] the DCM ``xi`` is outside the capture region of the gait from t (0 in it).

    The region of :func:`capture_region` over :func:`gait_pieces`: outside it no ZMP in
    the supports and no landing change in the step regions brings the DCM back.
    """
    supports, changes = gait_pieces(timing, t, feet, sole, max_reach, min_lateral,
                                    center=center)
    return distance_outside(xi, capture_region(omega, supports, changes))


def gait_bounds(mass: float, omega: float, timing: Timing, t: float, feet: dict[int, Foot],
                xi0: npt.ArrayLike, direction: npt.ArrayLike, sole: Sole = Sole(),
                max_reach: float = 0.4, min_lateral: float = 0.16,
                horizon: float = 8.0, center: float = 0.0) -> Limits:
    """Kick bounds [N·s] of a push at time t along ``direction``, from DCM ``xi0``.

    The LIP walks the gait of :func:`gait_pieces`; the bounds are :func:`push_bounds`.
    """
    supports, changes = gait_pieces(timing, t, feet, sole, max_reach, min_lateral, horizon,
                                    center)
    return push_bounds(mass, omega, xi0, direction, supports, changes)


def timing_bounds(mass: float, omega: float, timing: Timing, t: float, feet: dict[int, Foot],
                  xi0: npt.ArrayLike, direction: npt.ArrayLike,
                  swings: Sequence[float], double_supports: Sequence[float],
                  earliest: float = 0.08, following: int = 3, sole: Sole = Sole(),
                  max_reach: float = 0.4, min_lateral: float = 0.16, horizon: float = 8.0,
                  center: float = 0.0) -> Limits:
    """:func:`gait_bounds` with step timing: the largest over the clocks the planner may take.

    The step in force (the one in single support at t, or whose double support it is) may
    have its single support any of ``swings`` [s] that ends at least ``earliest`` after t
    (the planner's ``freeze`` + ``MIN_REMAINING``), and the next double support any of
    ``double_supports`` (as :meth:`pushsim.planner.planner.Planner._timing_candidates`);
    the ``following`` steps after it take the same lengths, as the planner may re-time
    each in its turn. Each bound is the largest over those clocks and the clock in force.
    The reach of the swing in the time left is not counted, so the bounds can only be
    higher than what a planner with those limits captures: where a push exceeds them,
    no timing and no landing in the region catches it.
    """
    best = gait_bounds(mass, omega, timing, t, feet, xi0, direction, sole, max_reach,
                       min_lateral, horizon, center)
    ph = timing.phase_at(t)
    if ph.kind not in ("ss", "ds") or ph.stance == 0:
        return best
    k = ph.step
    ss_start = timing.phase(k, "ss").t0
    for ss in swings:
        if ss_start + ss < t + earliest:
            continue
        for ds in double_supports:
            clock = timing
            for j in range(k, k + 1 + following):
                clock = clock.retimed(j, ss, ds)
            got = gait_bounds(mass, omega, clock, t, feet, xi0, direction, sole, max_reach,
                              min_lateral, horizon, center)
            best = Limits(*(max(a, b) for a, b in zip(best, got, strict=True)))
    return best
