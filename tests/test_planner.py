"""The re-planning layer (planner/planner.py): horizons from the gait clock, every phase kind,
dense constraint checks of what it solves, the footstep limits, the fallbacks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from qp_checks import dense_check, refreshed_and_fresh, xi_end_of

from pushsim.planner.basis import evaluate
from pushsim.planner.gait import Command, Timing
from pushsim.planner.planner import Options, Planner, Request
from pushsim.planner.qp import assemble, reduce, unpack
from pushsim.planner.solvers import ITERATION_LIMIT, make_backend
from pushsim.planner.support import Foot, Sole, region
from pushsim.sim.robot.walker import Walker

OMEGA = math.sqrt(9.81 / 0.871)
LEFT, RIGHT = Foot(0.0, 0.09), Foot(0.0, -0.09)
MASS = 85.0


@pytest.fixture(scope="module")
def walked():
    """Requests a walker sends at chosen times of 6 steps in place (no push)."""
    times = [0.3, 1.0, 1.1, 1.3, 1.72, 2.6, 5.0, 5.3, 6.0]
    w = Walker(Timing(steps=6), Options(OMEGA), OMEGA)
    out = {}
    for k in range(int(6.2 / 1e-3)):
        t = k * 1e-3
        if any(abs(t - s) < 1e-9 for s in times):
            out[round(t, 3)] = w.request(t)
        w.tick(t)
        w.advance(np.zeros(2), 1e-3)
    return out


@pytest.mark.parametrize("t", [0.3, 1.0, 1.1, 1.3, 1.72, 2.6, 5.0, 5.3, 6.0])
def test_every_phase_solves_and_holds_densely(walked, t):
    """Stand, DS, SS, frozen landing, the final DS and the final stand (6 steps end at 5.5 s),
    each with the DCM kicked 2 cm forward."""
    planner = Planner(Timing(steps=6), Options(OMEGA))
    ph = planner.timing.phase_at(t)
    req = walked[t]
    req = req._replace(xi=req.xi + np.array([0.02, 0.0]))
    prob = planner.build(req).problem
    assert prob.pieces[0].duration == pytest.approx(min(ph.t1, t + 0.75) - t)
    plan = planner.plan(req)
    assert plan.status == "solved", (ph, plan.solver_status)
    mats = reduce(assemble(prob), prob)
    sol = make_backend("daqp").solve(mats, None, None)
    w, delta = unpack(sol.z, prob, mats)
    assert dense_check(prob, w, delta) <= 1e-7
    np.testing.assert_allclose(xi_end_of(prob, w), prob.xi_target + prob.tail_shift * delta,
                               atol=2e-3)
    tau = np.linspace(0.0, 1.0, 50)
    for i in range(len(prob.pieces)):  # OSQP (eps 1e-4, polished) against DAQP, as ZMP paths
        for a in range(2):
            gap = np.abs(evaluate(plan.w[a, i], tau) - evaluate(w[a, i], tau)).max()
            assert gap <= 1e-3, (i, a, gap)


def test_landing_frozen_close_to_touch_down():
    planner = Planner(Timing(), Options(OMEGA, freeze=0.05))
    assert planner.build(Request(1.6, np.zeros(2), np.zeros((3, 2)), LEFT, RIGHT)).changeable == 0
    frozen = planner.build(Request(1.72, np.zeros(2), np.zeros((3, 2)), LEFT, RIGHT,
                                   swing_landing=Foot(0.05, 0.1)))
    assert frozen.changeable == 1
    assert frozen.footsteps[0].foot == Foot(0.05, 0.1)  # the landing in force is kept


def test_footsteps_off_has_no_changeable_landing():
    planner = Planner(Timing(), Options(OMEGA, footstep_optimization=False))
    built = planner.build(Request(1.3, np.zeros(2), np.zeros((3, 2)), LEFT, RIGHT))
    assert built.changeable is None and built.problem.landing is None


@pytest.mark.parametrize("kick", [(55.0, 0.0), (0.0, 40.0), (-45.0, -20.0)])
def test_step_limits_hold_for_large_pushes(kick):
    planner = Planner(Timing(), Options(OMEGA))
    t = 1.25  # single support of step 0 starts: right stance, left swings
    req = Request(t, np.asarray(kick) / (MASS * OMEGA), np.array([RIGHT.xy, [0, 0], [0, 0]]),
                  LEFT, RIGHT)
    plan = planner.plan(req)
    assert plan.status in ("solved", "relaxed")
    land = plan.landing(0)
    rel = np.array([land.x, land.y]) - RIGHT.xy
    tol = 1e-6 if plan.polished else 2e-4  # unpolished OSQP: constraints to its eps 1e-4
    assert np.linalg.norm(rel) <= 0.4 + tol  # octagon inscribed in the 0.4 m circle
    assert rel[1] >= 0.16 - tol  # no crossing: the left foot stays left of the right


def test_walking_and_turning_horizons_solve_with_zero_change():
    for cmd in (Command(0.0, vx=0.3), Command(0.0, vx=0.2, yaw_rate=0.3), Command(0.0, vy=0.1)):
        planner = Planner(Timing(commands=(cmd,)), Options(OMEGA))
        req = Request(1.0, np.zeros(2), np.zeros((3, 2)), LEFT, RIGHT)
        plan = planner.plan(req)
        assert plan.status == "solved" and np.all(plan.delta == 0.0)
        nominal = planner.timing.landing(0, RIGHT)
        assert plan.footsteps[0].foot == nominal


def test_refreshed_qp_equals_a_fresh_one(walked):
    """The cached-matrices path (vectors only) builds exactly the QP a full assembly builds."""
    from pushsim.planner.planner import _matrix_key

    planner = Planner(Timing(steps=6), Options(OMEGA))
    req = walked[1.3]
    a = planner.build(req).problem
    # the same instant a step later: other feet, other DCM and ZMP state, same matrices
    b = a._replace(xi0=a.xi0 + np.array([0.03, -0.01]), p0=a.p0 + 0.01,
                   pins=tuple(p._replace(point=p.point + np.array([0.2, 0.0])) for p in a.pins),
                   pieces=tuple(pc._replace(region=pc.region._replace(d=pc.region.d + 0.05))
                                for pc in a.pieces))
    assert _matrix_key(a) == _matrix_key(b)
    fast, fresh = refreshed_and_fresh(a, b)
    np.testing.assert_allclose(fast.expand[1], fresh.expand[1], atol=1e-12)


def test_a_plan_past_the_planning_margin_goes_to_the_full_soles():
    """The robot plans inside soles shrunk by 3 cm; a DCM 8 cm ahead while standing, with
    footsteps off, cannot be caught there (relaxed), but can with the ZMP out to 5 mm from
    the toes: the fallback's plan is strict ("full_sole"), holds the fuller soles at every
    sampled instant and uses the room past the margin."""
    w = Walker(Timing(steps=6), Options(OMEGA), OMEGA)
    for k in range(300):
        w.tick(k * 1e-3)
        w.advance(np.zeros(2), 1e-3)
    req = w.request(0.3)
    req = req._replace(xi=req.xi + np.array([0.08, 0.0]))
    margin, full = Sole(margin=0.03), Sole(margin=0.005)
    opts = Options(OMEGA, footstep_optimization=False, sole=margin)
    assert Planner(Timing(steps=6), opts).plan(req).status == "relaxed"
    plan = Planner(Timing(steps=6), opts._replace(fallback_sole=full)).plan(req)
    assert plan.status == "full_sole"
    ts = plan.t0 + np.linspace(0.0, float(np.sum(plan.durations)), 400)
    zmp = np.array([plan.zmp(t) for t in ts])
    both = (req.left, req.right)
    assert np.all(region(both, full).violation(zmp) <= 1e-6)
    assert np.max(region(both, margin).violation(zmp)) > 0.01


def _standing_walker(options: Options) -> Walker:
    w = Walker(Timing(steps=6), options, OMEGA)
    for k in range(300):
        w.tick(k * 1e-3)
        w.advance(np.zeros(2), 1e-3)
    return w


def test_a_solve_stopped_at_its_iteration_limit_is_unsolved_and_counted():
    """Each QP solve stops at ``Options.solve_iterations``. A DCM 12 cm ahead, standing,
    footsteps off: the strict QPs are infeasible and the relaxed one solves. With the limit
    at the most a solve takes (DAQP stops on the limit's iteration, solved or not), that
    solve is unsolved and ``capped`` counts it; at 2 every solve stops, the relaxed QP on
    the fuller soles too (one solve more), and the re-plan fails. With the limit one
    above, the plan is the same to the bit as without one."""
    opts = Options(OMEGA, footstep_optimization=False, sole=Sole(margin=0.03),
                   fallback_sole=Sole(margin=0.005))
    req = _standing_walker(opts).request(0.3)
    req = req._replace(xi=req.xi + np.array([0.12, 0.0]))
    seen = []
    planner = Planner(Timing(steps=6), opts._replace(solve_iterations=None))
    solve = planner._solve

    def spy(*args):
        sol, mats = solve(*args)
        seen.append(sol.iterations)
        return sol, mats

    planner._solve = spy
    free = planner.plan(req)
    assert free.status == "relaxed" and free.capped == 0 and free.iterations == sum(seen)
    need = max(seen)
    assert need > 10, seen
    plan = Planner(Timing(steps=6), opts._replace(solve_iterations=2)).plan(req)
    assert plan.status == "failed" and plan.solver_status == ITERATION_LIMIT
    assert plan.capped == len(seen) + 1 and plan.iterations == 2 * plan.capped  # all stopped
    plan = Planner(Timing(steps=6), opts._replace(solve_iterations=need)).plan(req)
    assert plan.capped >= 1 and plan.iterations <= need * (len(seen) + 1)
    plan = Planner(Timing(steps=6), opts._replace(solve_iterations=need + 1)).plan(req)
    assert plan.status == "relaxed" and plan.capped == 0 and plan.iterations == free.iterations
    assert np.array_equal(plan.w, free.w) and np.array_equal(plan.delta, free.delta)


def test_summary_counts_re_plans_with_a_solve_at_its_iteration_limit():
    """A tight limit on the two-LIP model, pushed: the re-plans with a solve stopped there
    are counted (planner.capped, capped_solves), and those that failed are among
    kept_previous."""
    from pushsim.sim.config.scenario import Push, load_scenario
    from pushsim.sim.outputs.summary import build_summary
    from pushsim.sim.plants.lip import run_lip

    sc = load_scenario("stand")
    sc = sc.replace(duration=2.0, push=(Push(t=1.0, impulse=30.0),))
    r = run_lip(sc, options={"solve_iterations": 3}, shadows=False)
    pl = build_summary(sc, "lip", r, 1.0)["planner"]
    capped = r.trace.replans.column("capped")
    assert pl["capped"] == np.count_nonzero(capped) > 0
    assert pl["capped_solves"] == capped.sum() >= pl["capped"]
    status = r.trace.replans.column("status")
    assert pl["kept_previous"] == np.count_nonzero(status == "failed")


def test_a_plans_stored_piece_ends_give_the_zmp_of_its_durations_to_the_bit():
    """Plan.zmp through the ends the planner stores is the cumsum path's, at and between
    the piece boundaries and past the horizon, for the ZMP and its two derivatives."""
    planner = Planner(Timing(commands=(Command(0.0, vx=0.3),)), Options(OMEGA))
    plan = planner.plan(Request(1.0, np.zeros(2), np.zeros((3, 2)), LEFT, RIGHT))
    assert plan.ends == tuple(np.cumsum(plan.durations))
    bare = plan._replace(ends=())
    edges = plan.t0 + np.r_[0.0, np.cumsum(plan.durations)]
    times = np.r_[np.linspace(plan.t0 - 0.1, edges[-1] + 0.5, 997), edges, edges - 1e-12]
    for t in times:
        for order in range(3):
            np.testing.assert_array_equal(plan.zmp(float(t), order), bare.zmp(float(t), order))


def test_only_osqp_gets_the_structures_sparsity_pattern(walked):
    """DAQP is dense and reads no pattern: the planner builds none for it (1.7-3.6 ms on
    each structure's first re-plan); OSQP, set up on a fixed pattern, gets one a structure."""
    req = walked[1.3]
    daqp, osqp = (Planner(Timing(steps=6), Options(OMEGA, solver=s)) for s in ("daqp", "osqp"))
    assert daqp.plan(req).status == osqp.plan(req).status == "solved"
    assert not daqp._patterns and len(osqp._patterns) == 1


def test_both_solvers_relax_the_same_push_to_the_same_zmp():
    """The relaxed QP, DAQP's form (the DCM's miss as variables) and OSQP's (the same
    penalty in P, the form OSQP converges on): a DCM 12 cm ahead, standing, footsteps off,
    gives the same ZMP along the push to OSQP's tolerance (2 mm), on the soles. Across it
    the plans differ by up to 3.8 cm, as they did before the new form on 2026-12-22:
    there only the smoothness cost, weak against the 1e6 penalty, decides, and OSQP stops
    at its relative tolerance."""
    opts = Options(OMEGA, footstep_optimization=False, sole=Sole(margin=0.03))
    req = _standing_walker(opts).request(0.3)
    req = req._replace(xi=req.xi + np.array([0.12, 0.0]))
    plans = [Planner(Timing(steps=6), opts._replace(solver=s)).plan(req) for s in ("daqp", "osqp")]
    assert [p.status for p in plans] == ["relaxed", "relaxed"]
    ts = req.t + np.linspace(0.0, float(np.sum(plans[0].durations)), 300)
    zmp = [np.array([p.zmp(t) for t in ts]) for p in plans]
    assert np.abs(zmp[0][:, 0] - zmp[1][:, 0]).max() <= 2e-3
    both = region((req.left, req.right), Sole(margin=0.03))
    assert np.all(both.violation(zmp[0]) <= 1e-6) and np.all(both.violation(zmp[1]) <= 1e-4)


def test_speed_up_only_never_offers_a_longer_swing():
    """Re-timing candidates in a swing (0.5 s in force): any length nearest first, or with
    ``speed_up_only`` (IHMC's swing speed-up) only shorter ones."""
    req = Request(1.3, np.zeros(2), np.array([RIGHT.xy, [0, 0], [0, 0]]), LEFT, RIGHT)
    ss0 = Timing().single_support(0)

    def swings(**kw):
        planner = Planner(Timing(), Options(OMEGA, timing=True, **kw))
        return {tm.single_support(0) for tm in planner._timing_candidates(req)}

    assert any(ss > ss0 for ss in swings())
    shorter = swings(speed_up_only=True)  # the one in force may stay, with a shorter DS after
    assert shorter and max(shorter) == ss0 and min(shorter) < ss0
