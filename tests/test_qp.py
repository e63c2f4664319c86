"""The ZMP/footstep QP (35) on a walking-in-place horizon: constraints hold densely,
no push -> footstep change exactly zero, large push -> the footstep moves."""

from __future__ import annotations

import math

import numpy as np
import pytest
from qp_checks import dense_check, xi_end_of

from pushsim.planner.cyclic import in_place_xi, tail_xi
from pushsim.planner.qp import (
    Landing,
    Piece,
    Pin,
    Problem,
    assemble,
    reduce,
    structural_pattern,
    structure_key,
    unpack,
)
from pushsim.planner.solvers import make_backend
from pushsim.planner.support import Foot, Sole, region

OMEGA = math.sqrt(9.81 / 0.87)
T_SS, T_DS = 0.5, 0.25
LEFT, RIGHT = Foot(0.0, 0.09), Foot(0.0, -0.09)
SOLE = Sole()
MASS = 85.0


def in_place_problem(dxi=(0.0, 0.0), degree=9, footsteps=True, remaining=T_SS, **kw) -> Problem:
    """SS on the right foot (left swinging) with ``remaining`` s left, then two steps."""
    r, l = RIGHT, LEFT
    pieces = (
        Piece(remaining, region((r,), SOLE), 0.0),
        Piece(T_DS, region((r, l), SOLE), "ramp"),
        Piece(T_SS, region((l,), SOLE), 1.0),
        Piece(T_DS, region((l, r), SOLE), 1.0),
        Piece(T_SS, region((r,), SOLE), 1.0),
    )
    pins = (Pin(2, 0.0, l.xy, 1.0), Pin(4, 0.0, r.xy, 1.0), Pin(4, 1.0, r.xy, 1.0))
    # Nominal DCM now: the bounded solution under the nominal ZMP from now on.
    xi_end = in_place_xi(l.xy, r.xy, T_SS, T_DS, OMEGA)
    nominal = [(remaining, r.xy, r.xy), (T_DS, r.xy, l.xy), (T_SS, l.xy, l.xy),
               (T_DS, l.xy, r.xy), (T_SS, r.xy, r.xy)]
    t_h = remaining + 2 * (T_SS + T_DS)
    xi0 = tail_xi(nominal, OMEGA) - math.exp(-OMEGA * t_h) * r.xy + math.exp(-OMEGA * t_h) * xi_end
    landing = Landing(l.xy, r.xy, 0.0, 1.0) if footsteps else None
    return Problem(OMEGA, degree, pieces, pins,
                   p0=np.array([r.xy, [0, 0], [0, 0]], dtype=float),
                   xi0=xi0 + np.asarray(dxi), xi_target=xi_end, tail_shift=np.ones(2),
                   xi_p_virt=np.zeros(2), landing=landing, **kw)


def solve(problem: Problem, solver="osqp"):
    backend = make_backend(solver)
    mats = reduce(assemble(problem), problem)
    sol = backend.solve(mats, structure_key(problem), structural_pattern(problem))
    assert sol.found, sol.status
    return (*unpack(sol.z, problem, mats), sol)


def test_no_push_no_footstep_change_and_inside():
    prob = in_place_problem()
    w, delta, sol = solve(prob)
    assert np.all(delta == 0.0), delta  # exactly zero, by the l1 term
    assert dense_check(prob, w, delta) <= 1e-7
    target = prob.xi_target + prob.tail_shift * delta
    np.testing.assert_allclose(xi_end_of(prob, w), target, atol=2e-4)


def test_medium_push_moves_zmp_only():
    dxi = np.array([0.5 / MASS / OMEGA * 10, 0.0])  # 5 N*s forward
    prob = in_place_problem(dxi)
    w, delta, _ = solve(prob)
    base_w, _, _ = solve(in_place_problem())
    assert np.all(delta == 0.0)
    assert np.max(np.abs(w - base_w)) > 1e-3
    assert dense_check(prob, w, delta) <= 1e-7


def test_large_push_changes_footstep():
    dxi = np.array([40.0 / MASS / OMEGA, 0.0])  # 40 N*s forward at the start of SS
    prob = in_place_problem(dxi)
    w, delta, _ = solve(prob)
    assert delta[0] > 0.05 and abs(delta[1]) < 0.05
    assert dense_check(prob, w, delta) <= 1e-6
    target = prob.xi_target + prob.tail_shift * delta
    np.testing.assert_allclose(xi_end_of(prob, w), target, atol=2e-3)


def test_footsteps_off_is_infeasible_for_large_push():
    dxi = np.array([60.0 / MASS / OMEGA, 0.0])
    prob = in_place_problem(dxi, footsteps=False)
    backend = make_backend("osqp")
    with pytest.warns(UserWarning, match="OSQP did not solve"):
        sol = backend.solve(reduce(assemble(prob), prob), structure_key(prob),
                            structural_pattern(prob))
    assert not sol.found and sol.z is None


def test_daqp_agrees_with_osqp():
    dxi = np.array([30.0 / MASS / OMEGA, 0.02])
    prob = in_place_problem(dxi)
    w1, d1, _ = solve(prob, "osqp")
    w2, d2, _ = solve(prob, "daqp")
    np.testing.assert_allclose(d1, d2, atol=1e-4)


def test_reduction_is_exact():
    """Eliminating (21)-(23) changes neither the optimum nor any constraint."""
    prob = in_place_problem(np.array([25.0 / MASS / OMEGA, 0.01]))
    full = assemble(prob)
    red = reduce(full, prob)
    daqp = make_backend("daqp")
    z_full = daqp.solve(full, None, None).z
    z_red = daqp.solve(red, None, None).z
    expanded = red.expand[0] @ z_red + red.expand[1]
    np.testing.assert_allclose(expanded, z_full, atol=1e-7)
    eq = full.l == full.u
    np.testing.assert_allclose(full.A[eq] @ expanded, full.l[eq], atol=1e-9)
    # and the cheaper assembly without the chain rows reduces to the same QP
    lean = reduce(assemble(prob, chain=False), prob)
    np.testing.assert_allclose(lean.A, red.A, atol=1e-12)
    np.testing.assert_allclose(lean.u, red.u, atol=1e-12)


def test_relaxed_cyclic_criterion_when_infeasible():
    """The fallback: a push no ZMP can absorb gets the closest bounded plan, inside the sole."""
    prob = in_place_problem(np.array([60.0 / MASS / OMEGA, 0.0]), footsteps=False)
    sol = make_backend("daqp").solve(reduce(assemble(prob, relax=1e6), prob), None, None)
    assert sol.found
    mats = reduce(assemble(prob, relax=1e6), prob)
    w, delta = unpack(sol.z, prob, mats)
    assert np.all(delta == 0.0)
    assert dense_check(prob, w, delta) <= 1e-7  # support still holds exactly
    miss = xi_end_of(prob, w) - prob.xi_target
    assert miss[0] > 0.05  # the DCM ends ahead of the cyclic target: it could not be met


@pytest.mark.parametrize("impulse, angle, rho", [(40.0, 0.0, 1e2), (90.0, 135.0, 1e6)])
def test_relaxed_miss_is_the_dcm_miss_and_the_penalty_optimum(impulse, angle, rho):
    """The relaxed QP carries the DCM's miss at the horizon's end as two variables s with
    the cost rho |s|². They are the miss of the plan it returns (integrated independently),
    and the plan is the optimum of the same penalty put into P, as it was before 2026-12-22
    (on problems small enough for that form's conditioning). At rho = 100 the miss (12 cm)
    is traded against the ZMP's smoothness, so the plan depends on the weight; 90 N·s
    backward and sideways cannot be caught (a miss of 174 m, 2 s ahead)."""
    a = math.radians(angle)
    prob = in_place_problem(impulse / MASS / OMEGA * np.array([math.cos(a), math.sin(a)]))
    mats = reduce(assemble(prob, relax=rho), prob)
    sol = make_backend("daqp").solve(mats, None, None)
    assert sol.found, sol.status
    w, delta = unpack(sol.z, prob, mats)
    miss = sol.z[-2:]
    assert np.linalg.norm(miss) > 0.05  # the strict QP has no solution in either case
    target = prob.xi_target + prob.tail_shift * delta
    np.testing.assert_allclose(xi_end_of(prob, w) - target, miss, atol=2e-4)
    assert dense_check(prob, w, delta) <= 1e-7
    # the penalty in P: the criterion's rows (a z - decay s = b) folded into the cost
    decay = math.exp(-OMEGA * sum(pc.duration for pc in prob.pieces))
    n = len(mats.q) - 2
    rows = [axis * mats.n_eq_axis + len(prob.pins) for axis in range(2)]
    assert np.allclose(mats.A[rows, n:], -decay * np.eye(2))
    keep = np.setdiff1d(np.arange(len(mats.l)), rows)
    pen_p, pen_q = mats.P[:n, :n].copy(), mats.q[:n].copy()
    for r in rows:
        a, b = mats.A[r, :n], mats.l[r]
        pen_p += (2.0 * rho / decay**2) * np.outer(a, a)
        pen_q -= (2.0 * rho / decay**2) * b * a
    pen = mats._replace(P=pen_p, q=pen_q, A=mats.A[keep, :n], l=mats.l[keep], u=mats.u[keep])
    ref = make_backend("daqp").solve(pen, None, None)
    assert ref.found, ref.status
    np.testing.assert_allclose(sol.z[:n], ref.z, atol=1e-5)


def test_daqp_reports_a_qp_it_cannot_set_up_instead_of_raising():
    """A Hessian whose Cholesky fails (not convex): DAQP's setup returns -5 and its solve
    would raise; the backend says "no solution" (the planner then falls back, counted)
    and keeps no broken workspace, so the next solve of that structure sets up afresh."""
    from pushsim.planner.qp import Matrices

    backend = make_backend("daqp")
    bad = Matrices(np.diag([1.0, -1.0]), np.zeros(2), np.eye(2), -np.ones(2), np.ones(2), 2)
    with pytest.warns(UserWarning, match="set up"):
        sol = backend.solve(bad, "k", None)
    assert not sol.found and "setup" in sol.status
    good = bad._replace(P=np.eye(2), q=np.array([-0.5, 0.5]))
    sol = backend.solve(good, "k", None)
    assert sol.found and np.allclose(sol.z, [0.5, -0.5])
