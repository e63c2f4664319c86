"""Independent checks of a QP solution: every constraint at dense samples, DCM by integration."""

from __future__ import annotations

import math

import numpy as np

from pushsim.planner.basis import evaluate
from pushsim.planner.qp import Problem, _shift_pair, assemble, reduce, refresh, start_columns


def dense_check(problem: Problem, w, delta, n=200, delta2=None):
    """Every constraint at n samples per piece (not only where the QP placed its rows).

    ``delta2``: the second changeable landing's change (multi-step capture), if any.
    """
    tau = np.linspace(0, 1, n)
    worst = -np.inf
    d2 = np.zeros(2) if delta2 is None else np.asarray(delta2)
    for i, pc in enumerate(problem.pieces):
        p = np.stack([evaluate(w[a, i], tau) for a in range(2)], axis=1)
        g0, g1 = _shift_pair(pc.shift)
        g = (g0 + (g1 - g0) * tau)[:, None]
        h0, h1 = _shift_pair(pc.shift2)
        h = (h0 + (h1 - h0) * tau)[:, None]
        shifted = p - g * delta - h * d2
        worst = max(worst, float(np.max(pc.region.violation(shifted))))
        if i:  # continuity of position, velocity, acceleration
            for order in range(3):
                prev = [evaluate(w[a, i - 1], 1.0, order, problem.pieces[i - 1].duration)[0]
                        for a in range(2)]
                cur = [evaluate(w[a, i], 0.0, order, pc.duration)[0] for a in range(2)]
                np.testing.assert_allclose(prev, cur, atol=1e-6 * 10**order)
    for pin in problem.pins:
        p = [evaluate(w[a, pin.piece], pin.tau)[0] for a in range(2)]
        np.testing.assert_allclose(p, pin.point + pin.shift * delta + pin.shift2 * d2,
                                   atol=1e-6)
    return worst


def xi_end_of(problem, w):
    """Integrate the DCM through the planned ZMP by fine steps (independent of a_cyc)."""
    xi = problem.xi0.copy()
    for i, pc in enumerate(problem.pieces):
        n = 2000
        dt = pc.duration / n
        for k in range(n):
            tau = (k + 0.5) / n
            p = np.array([evaluate(w[a, i], tau)[0] for a in range(2)])
            xi = p + (xi - p) * math.exp(problem.omega * dt)
    return xi




def refreshed_and_fresh(a: Problem, b: Problem):
    """``b``'s reduced QP by the cached-matrices path from ``a``'s assembly, and assembled anew.

    Checks every matrix and vector of the two agree (1e-12) and returns them.
    """
    full_a = assemble(a, chain=False)
    red_a = reduce(full_a, a)
    fresh = reduce(assemble(b, chain=False), b)
    fast = refresh(b, start_columns(full_a, a), red_a, {}, ~np.any(red_a.A, axis=1))
    for name in ("P", "A", "q", "l", "u"):
        np.testing.assert_allclose(getattr(fast, name), getattr(fresh, name), atol=1e-12,
                                   err_msg=name)
    return fast, fresh
