"""Multi-step capture (``Options.capture_steps = 2``): the landing after the changeable one
changes too, on top of it (pushsim.planner.qp.Problem.second)."""

from __future__ import annotations

import math

import numpy as np
from qp_checks import dense_check, refreshed_and_fresh, xi_end_of

from pushsim.planner.gait import Timing
from pushsim.planner.planner import Options, Planner, Request, _matrix_key
from pushsim.planner.qp import Problem, assemble, n_wf, reduce, structure_key, unpack, unpack_second
from pushsim.planner.support import Foot

OMEGA = math.sqrt(9.81 / 0.871)
LEFT, RIGHT = Foot(0.0, 0.09), Foot(0.0, -0.09)
T_SWING = 1.5  # step 0: the right foot stands, the left swings and lands at 1.75 s


def _inward(vy: float, t: float = T_SWING) -> Request:
    """In step 0's swing, the CoM 4 cm right of the centre moving right (toward the stance
    foot, the swing foot's far side) at ``vy`` [m/s]."""
    com = np.array([0.0, -0.04])
    return Request(t, com + np.array([0.0, vy]) / OMEGA,
                   np.array([[0.0, -0.05], [0.0, 0.0], [0.0, 0.0]]), LEFT, RIGHT)


def _planner(steps: int) -> Planner:
    return Planner(Timing(), Options(OMEGA, capture_steps=steps))


def test_an_inward_push_is_caught_by_the_stance_foot_stepping_out_next():
    """A push toward the stance foot: the swinging left foot can come in only to the
    region's least width (2 cm), so with one changeable landing no strict plan exists;
    with two the right foot's next landing steps out, and the plan is strict."""
    req = _inward(-0.2)
    one, two = _planner(1).plan(req), _planner(2).plan(req)
    assert one.status == "relaxed"
    assert two.status == "solved"
    assert two.changed_step == 0
    assert np.allclose(two.delta, [0.0, -0.02], atol=1e-6)  # the left foot at its least width
    assert two.delta2[1] < -0.1  # the right foot out by more than 10 cm
    right = two.landing(1)
    nominal = one.landing(1)
    assert right is not None and nominal is not None
    np.testing.assert_allclose(right.xy, nominal.xy + two.delta2, atol=1e-9)
    # later steps follow both changes
    third = two.landing(2)
    assert third is not None
    np.testing.assert_allclose(third.y, 0.09 + two.delta[1] + two.delta2[1], atol=1e-9)


def test_both_landings_hold_every_constraint_and_the_dcm_lands_on_the_tail():
    """The solution against every constraint at dense samples (regions moved by both
    changes), and the DCM integrated through the plan at the horizon's end on the nominal
    tail's, moved by both changes (31)."""
    planner = _planner(2)
    req = _inward(-0.2)
    prob = planner.build(req).problem
    assert prob.second is not None and n_wf(prob) == 8
    full = assemble(prob, chain=False)
    red = reduce(full, prob)
    plan = planner.plan(req)
    w = plan.w
    d1, d2 = plan.delta, plan.delta2
    assert dense_check(prob, w, d1, delta2=d2) <= 1e-6
    xi_end = xi_end_of(prob, w)
    target = prob.xi_target + prob.tail_shift * d1 + prob.tail_shift2 * d2
    np.testing.assert_allclose(xi_end, target, atol=2e-4)
    # the second landing inside its region about the first, moved: at least the least
    # width across, within the octagon's reach
    first, second = plan.landing(0), plan.landing(1)
    rel = second.xy - first.xy
    assert -rel[1] >= 0.16 - 1e-6
    normals = [(math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)) for k in range(8)]
    assert max(float(np.dot(n, rel)) for n in normals) <= 0.4 * math.cos(math.pi / 8) + 1e-6
    assert red.A.shape[1] == full.A.shape[1] - 6 * len(prob.pieces)  # 3 per piece, per axis
    w2, d_unpacked = unpack(np.zeros(red.A.shape[1]), prob, red)
    assert w2.shape == w.shape and d_unpacked.shape == (2,)


def test_a_small_push_moves_neither_landing():
    """The l1 price (35) holds for the second landing too: a small push moves nothing."""
    plan = _planner(2).plan(_inward(-0.02))
    assert plan.status == "solved"
    assert not plan.delta.any() and not plan.delta2.any()


def test_one_changeable_landing_is_the_papers_problem():
    """capture_steps 1 builds no second landing and 4 footstep variables."""
    prob = _planner(1).build(_inward(-0.2)).problem
    assert prob.second is None and prob.tail_shift2 is None and n_wf(prob) == 4
    assert not any(pc.shift2 for pc in prob.pieces)
    two = _planner(2).build(_inward(-0.2)).problem
    assert structure_key(prob) != structure_key(two)
    assert _matrix_key(prob) != _matrix_key(two)
    assert assemble(two).A.shape[1] == assemble(prob).A.shape[1] + 4


def test_no_second_landing_past_the_last_step():
    """On a walk of one step there is no landing after the changeable one."""
    planner = Planner(Timing(steps=1), Options(OMEGA, capture_steps=2))
    prob = planner.build(_inward(-0.2)).problem
    assert prob.landing is not None and prob.second is None


def test_refreshed_qp_with_two_landings_equals_a_fresh_one():
    """The cached-matrices path with the second landing's rows: only the state moved."""
    planner = _planner(2)
    a = planner.build(_inward(-0.1)).problem
    b = planner.build(_inward(-0.25)).problem
    assert _matrix_key(a) == _matrix_key(b)
    fast, _ = refreshed_and_fresh(a, b)
    assert fast.A.shape[1] > 0


def test_the_second_change_is_read_from_its_own_variables():
    """unpack_second reads w_f2 (after w_f), and zeros for a problem with one landing."""
    prob = _planner(2).build(_inward(-0.2)).problem
    nc = 2 * len(prob.pieces) * (prob.degree + 1)
    z = np.zeros(nc + 8)
    z[nc:nc + 4] = [0.1, 0.0, 0.0, 0.0]  # Delta = (+0.1, 0)
    z[nc + 4:nc + 8] = [0.0, 0.0, 0.0, 0.2]  # Delta2 = (0, -0.2)
    np.testing.assert_allclose(unpack(z, prob)[1], [0.1, 0.0])
    np.testing.assert_allclose(unpack_second(z, prob), [0.0, -0.2])
    one: Problem = _planner(1).build(_inward(-0.2)).problem
    assert not unpack_second(np.zeros(nc + 4), one).any()


def test_a_relaxed_plan_changes_one_landing():
    """Past what both landings can strictly catch, the relaxed fallback is the paper's
    relaxed QP with one changeable landing: the second stays nominal (its swings between
    relaxed re-plans: planner/README.md)."""
    plan = _planner(2).plan(_inward(-0.4))
    assert plan.status == "relaxed"
    assert plan.delta[1] < 0.0 and not plan.delta2.any()
    one = _planner(1).plan(_inward(-0.4))
    np.testing.assert_array_equal(plan.w, one.w)


def test_the_capture_strategy_is_all_with_two_changeable_landings():
    """``capture`` plans as ``all`` does, with capture_steps 2; ``all`` keeps one."""
    from pushsim.sim.config.resources import builtin_scenarios
    from pushsim.sim.config.scenario import load_scenario
    from pushsim.sim.config.strategy import apply, upper_body

    sc = load_scenario(builtin_scenarios()["walk_in_place"])
    every, _ = apply(sc, "all")
    capture, on = apply(sc, "capture")
    assert on and upper_body("capture")
    assert every.planner.capture_steps == 1 and capture.planner.capture_steps == 2
    assert capture.planner.model_copy(update={"capture_steps": 1}) == every.planner


def test_a_runs_record_gives_back_both_changes_and_the_nominal_footsteps():
    """The plan log keeps Delta2, and the Rerun log's nominal footsteps take both off."""
    from pushsim.sim.outputs.records import plan_footsteps
    from pushsim.sim.planning.runlog import PlanRecord

    req = _inward(-0.2)
    plan = _planner(2).plan(req)
    rec = PlanRecord.of(plan)
    np.testing.assert_array_equal(rec.delta2, plan.delta2)
    _, nominal = plan_footsteps(rec)
    gait = _planner(2).build(req).footsteps  # the gait's landings in the horizon
    for n, g in zip(nominal, gait, strict=True):
        np.testing.assert_allclose(n.xy, g.foot.xy, atol=1e-12)
