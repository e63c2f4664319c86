"""Distribution of the modified ZMP into per-foot CoP targets and the load split between the feet.

* Single support: the stance foot takes the whole modified ZMP; the swing foot has
  no target (its ankle damping relaxes it to flat).
* Double support: the left foot's share ``a`` of the load and the CoP targets
  ``c_L``, ``c_R`` (each in its own sole, with the margin) realize the modified ZMP,
  ``a c_L + (1 - a) c_R = p_mod``. First in closed form: ``a`` is where p_mod lies
  along the ankle-to-ankle axis (clipped to [0, 1]) and both CoPs are their ankle
  points shifted by the rest, ``d = p_mod - (r + a (l - r))``. Where that puts a CoP
  outside its sole, a small QP (:func:`_clipped`) finds the split and the CoPs
  nearest to it that still sum to p_mod. The force difference control
  (:mod:`pushsim.stabilizer.force_difference`) then realizes the split.

Until this law the CoPs were the ankle points shifted by the stabilizer's offset
``p_mod - p_ref`` and the split came from p_mod alone, which sums to p_mod only when
the plan's ZMP lies on the ankle axis. Walking at 0.3 m/s the feet are staggered and
the plan's ZMP runs heel to toe, so in double support the asked ZMP was 21 mm from the
modified one on average (39 mm at the 95th percentile, 47 mm at most), and after a
backward push, with p_mod along the heels' diagonal edge, up to 0.2 m.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import daqp
import numpy as np

from pushsim.planner.gait import LEFT, RIGHT, Phase
from pushsim.planner.support import Foot, Sole, polygon, project, region

# the QP's cost of moving the split from the closed form's, against the CoPs' misses
# weighted by their loads: a 0.1 change of share costs what a 1 cm miss of a fully
# loaded CoP does
SPLIT_WEIGHT = 0.01
EXACT = 1e-9  # [m] a closed-form CoP moved less than this by its sole was not clipped


class Split(NamedTuple):
    """Per-foot CoP targets [m] (None: no target) and the left foot's share of the load."""

    cops: Mapping[int, np.ndarray | None]
    share: float | None  # None in single support


def distribute(phase: Phase, feet: dict[int, Foot], p_mod: np.ndarray, sole: Sole) -> Split:
    """The modified ZMP as CoP targets and a load split that realize it (module docstring).

    Args:
        phase: The gait phase now (its ``kind`` "ss", "ds" or "stand", and the stance foot).
        feet: Footholds keyed ``LEFT`` and ``RIGHT``.
        p_mod: The modified ZMP [m], (2,), inside the support polygon of ``sole``.
        sole: Sole each target keeps inside (with its margin).
    """
    p_mod = np.asarray(p_mod, float)
    if phase.kind == "ss":
        return Split({phase.stance: p_mod.copy(), -phase.stance: None}, None)
    left, right = feet[LEFT].xy, feet[RIGHT].xy
    axis = left - right
    share = min(max(float((p_mod - right) @ axis / max(axis @ axis, 1e-12)), 0.0), 1.0)
    rest = p_mod - (right + share * axis)
    wanted = {LEFT: left + rest, RIGHT: right + rest}
    rings = {side: polygon((feet[side],), sole) for side in (LEFT, RIGHT)}
    cops = {side: project(wanted[side], rings[side]) for side in (LEFT, RIGHT)}
    if all(np.linalg.norm(cops[s] - wanted[s]) <= EXACT for s in (LEFT, RIGHT)):
        return Split(cops, share)
    exact = _clipped(feet, p_mod, sole, share, wanted, rings)
    return exact if exact is not None else Split(cops, share)


def _clipped(feet: dict[int, Foot], p_mod: np.ndarray, sole: Sole, share: float,
             wanted: dict[int, np.ndarray], rings: dict[int, np.ndarray]) -> Split | None:
    """The split and CoPs nearest to the closed form's that sum to p_mod, by a QP.

    Variables ``x = (a, m)`` with ``m = a c_L`` the left foot's moment (the right one's is
    ``p_mod - m``), so that both soles are linear constraints: ``n . m <= a b`` for the
    left sole's half-planes ``n . c <= b``, ``n . (p_mod - m) <= (1 - a) b`` for the right
    one's, ``0 <= a <= 1``. Cost: ``|m - a w_L|² + |p_mod - m - (1 - a) w_R|²`` (each
    CoP's miss weighted by its load) plus ``SPLIT_WEIGHT (a - a_0)²``. None when no split
    realizes p_mod (outside the feet's hull) or DAQP fails: the caller keeps the clipped
    closed form.
    """
    wl, wr = wanted[LEFT], wanted[RIGHT]
    # residuals r1 = A1 x, r2 = A2 x + c2 of the two CoP misses, and sqrt(w) (a - a_0)
    a1 = np.array([[-wl[0], 1.0, 0.0], [-wl[1], 0.0, 1.0]])
    a2 = np.array([[wr[0], -1.0, 0.0], [wr[1], 0.0, -1.0]])
    c2 = p_mod - wr
    hess = 2.0 * (a1.T @ a1 + a2.T @ a2)
    hess[0, 0] += 2.0 * SPLIT_WEIGHT
    grad = 2.0 * (a2.T @ c2)
    grad[0] -= 2.0 * SPLIT_WEIGHT * share
    hl, hr = region((feet[LEFT],), sole), region((feet[RIGHT],), sole)
    rows = np.vstack([np.column_stack([-hl.d, hl.A]), np.column_stack([hr.d, -hr.A])])
    upper = np.concatenate([np.zeros(len(hl.d)), hr.d - hr.A @ p_mod])
    lower = np.full(len(rows), -1e20)
    x, _, flag, _ = daqp.solve(hess + 1e-12 * np.eye(3), grad, rows,
                               np.concatenate([[1.0], upper]), np.concatenate([[0.0], lower]))
    if flag < 1:
        return None
    a, m = min(max(float(x[0]), 0.0), 1.0), np.asarray(x[1:], float)
    # a foot with (almost) no load: its CoP is arbitrary, the wanted one where it can be
    left = m / a if a > 1e-6 else wl
    right = (p_mod - m) / (1.0 - a) if a < 1.0 - 1e-6 else wr
    return Split({LEFT: project(left, rings[LEFT]), RIGHT: project(right, rings[RIGHT])}, a)
