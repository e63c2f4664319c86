"""The planner only asks for steps the swing can make: the reachable box of a swing (closed
forms, the quintic's own demand at its edges), the QP holding a landing in the air to it,
and the two-LIP model obeying the same limit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushsim.planner.gait import Timing
from pushsim.planner.planner import Options, Planner, Request
from pushsim.planner.qp import assemble, reduce
from pushsim.planner.reach import quintic_demands
from pushsim.planner.support import Foot
from pushsim.sim.config.scenario import load_scenario
from pushsim.sim.plants.lip import run_lip
from pushsim.sim.robot.swing import SwingLimits, quintic_demand, reachable_box

OMEGA = math.sqrt(9.81 / 0.871)
LEFT, RIGHT = Foot(0.0, 0.09), Foot(0.0, -0.09)
LIM = SwingLimits()


@pytest.mark.parametrize("remaining", [0.45, 0.2, 0.1, 0.05])
def test_box_from_rest_is_the_closed_form(remaining):
    """From rest, each axis reaches min(a_max T² sqrt(3)/10, v_max T 8/15) either way."""
    lo, hi = reachable_box(np.zeros(2), np.zeros(2), np.zeros(2), remaining)
    half = min(LIM.max_acc * remaining**2 * math.sqrt(3) / 10, LIM.max_speed * remaining * 8 / 15)
    np.testing.assert_allclose(hi, half, rtol=0.01)
    np.testing.assert_allclose(lo, -half, rtol=0.01)


def test_box_edges_are_where_the_demand_meets_the_limits():
    """A swing already moving: landing at the box's edge needs the limit (to sampling),
    a little beyond it needs more. The axes are independent: checked one at a time."""
    p, v, a, T = np.array([0.1, 0.2]), np.array([1.2, -0.3]), np.array([-4.0, 2.0]), 0.15
    lo, hi = reachable_box(p, v, a, T)
    assert np.all(lo < hi)
    for axis in range(2):
        only = np.eye(2)[axis]
        for edge, past in ((hi[axis], 0.01), (lo[axis], -0.01)):
            speed, acc = quintic_demand(p * only, v * only, a * only, edge * only, T, 400)
            assert speed <= LIM.max_speed * 1.01 and acc <= LIM.max_acc * 1.01  # 24 samples
            assert max(speed / LIM.max_speed, acc / LIM.max_acc) == pytest.approx(1.0, abs=0.02)
            speed, acc = quintic_demand(p * only, v * only, a * only, (edge + past) * only, T,
                                        400)
            assert max(speed / LIM.max_speed, acc / LIM.max_acc) > 1.0


def test_the_demand_check_is_the_box_s_on_a_diagonal():
    """The box's corner is a landing the planner may ask for: the fall analysis's demand
    (per axis, as the box) calls it within the limits, where the norm of the two axes would
    be sqrt(2) over; a little past the corner on either axis is over."""
    p, v, a, T = np.zeros(2), np.zeros(2), np.zeros(2), 0.12
    lo, hi = reachable_box(p, v, a, T)
    speed, acc = quintic_demand(p, v, a, hi, T, 400)
    assert speed <= LIM.max_speed * 1.01 and acc <= LIM.max_acc * 1.01
    assert acc == pytest.approx(LIM.max_acc, rel=0.02)  # the acceleration binds at this T
    for axis in range(2):
        past = hi + 0.01 * np.eye(2)[axis]
        assert quintic_demand(p, v, a, past, T, 400)[1] > LIM.max_acc


def test_a_landing_in_the_air_stays_in_the_box():
    """A 60 N*s kick forward late in single support: the QP moves the landing only as far as
    the swing's box allows; without the box it goes to the octagon's 0.4 m."""
    planner = Planner(Timing(), Options(OMEGA))
    t = 1.62  # 0.13 s before touch-down of step 0 (left swings, right stance)
    box = (np.array([-0.05, 0.05]), np.array([0.12, 0.13]))
    req = Request(t, np.array([60.0, 0.0]) / (85.0 * OMEGA), np.array([RIGHT.xy, [0, 0], [0, 0]]),
                  LEFT, RIGHT, Foot(0.0, 0.09), swing_box=box)
    plan = planner.plan(req)
    assert plan.status in ("solved", "relaxed")
    land = plan.landing(0)
    assert box[0][0] - 1e-6 <= land.x <= box[1][0] + 1e-6
    assert box[0][1] - 1e-6 <= land.y <= box[1][1] + 1e-6
    assert land.x == pytest.approx(box[1][0], abs=1e-6)  # it wants more: at the edge
    free = Planner(Timing(), Options(OMEGA)).plan(req._replace(swing_box=None)).landing(0)
    assert free.x > box[1][0] + 0.1
    # the box's rows are in the QP the solver sees, with the box's bounds
    prob = planner.build(req).problem
    mats = reduce(assemble(prob), prob)
    assert prob.landing_box is not None and np.isfinite(mats.u).sum() > 0


@pytest.mark.slow
def test_the_lip_no_longer_survives_what_no_swing_can_do():
    """Walking on the spot, forward 0.1 s before touch-down: without swing limits the LIP
    survived 119 N*s by moving the landing 0.53 m in 0.1 s; with them it falls at 100."""
    sc = load_scenario("walk_in_place")
    t = sc.gait.step_start(22) + sc.gait.step_time - 0.1
    sc = sc.with_push(t=t, impulse=100.0, duration=0.05).replace(expect={})
    result = run_lip(sc, shadows=False)
    assert result.fell


def test_the_batched_swing_demand_is_the_one_at_a_time_demand_to_the_bit():
    """The fall analysis's swing demand, computed a batch of ticks at a time, is each
    tick's own :func:`quintic_demand`: time left and none, the target reached and not."""
    rng = np.random.default_rng(0)
    m = 600
    p, v, a, target = (rng.normal(size=(m, 2)) * s for s in (0.2, 0.5, 3.0, 0.2))
    remaining = rng.uniform(0.0, 0.6, m)
    remaining[::7] = 0.0
    target[::14] = p[::14]  # no time left, at the target: the motion's own rates
    speed, acc = quintic_demands(p, v, a, target, remaining)
    one = np.array([quintic_demand(p[i], v[i], a[i], target[i], float(remaining[i]))
                    for i in range(m)])
    np.testing.assert_array_equal(speed, one[:, 0])
    np.testing.assert_array_equal(acc, one[:, 1])
    assert np.isinf(speed[7]) and np.isfinite(speed[14]) and np.isfinite(speed[1])


def _box_one_at_a_time(p, v, a, remaining, limits):
    """reachable_box as first written: one quintic per probe target, one pass per limit."""
    from pushsim.planner.reach import _quintic, _rates

    p, v, a = (np.asarray(x, float)[:2] for x in (p, v, a))
    s = np.linspace(0.0, remaining, 25)[1:, None]
    lo, hi = np.full(2, -np.inf), np.full(2, np.inf)
    at_zero = _rates(_quintic(p, v, a, np.zeros(2), remaining), s)
    at_one = _rates(_quintic(p, v, a, np.ones(2), remaining), s)
    for v0, k1, limit in zip(at_zero, at_one, (limits.max_speed, limits.max_acc), strict=True):
        k = k1 - v0
        ok = np.abs(k) > 1e-9
        with np.errstate(divide="ignore", invalid="ignore"):
            b1 = np.where(ok, (limit - v0) / k, np.inf)
            b2 = np.where(ok, (-limit - v0) / k, -np.inf)
        upper = np.where(k > 0, b1, np.where(ok, b2, np.inf))
        lower = np.where(k > 0, b2, np.where(ok, b1, -np.inf))
        bad = ~ok & (np.abs(v0) > limit)
        hi = np.minimum(hi, np.where(bad, -np.inf, upper).min(axis=0))
        lo = np.maximum(lo, np.where(bad, np.inf, lower).max(axis=0))
    return lo, hi


@pytest.mark.slow
def test_the_stacked_box_is_the_one_target_at_a_time_box_to_the_bit():
    """reachable_box probes both targets and both limits in one stacked pass, on its own
    sample grid (numpy's linspace steps): the boxes of one target and one limit at a time
    on np.linspace, to the bit, including motions at rest and at the limits' edge."""
    from pushsim.planner.reach import _grid

    rng = np.random.default_rng(1)
    for i in range(3000):
        p, v, a = rng.normal(size=2) * 0.3, rng.normal(size=2) * 2.0, rng.normal(size=2) * 50
        if i % 9 == 0:
            v, a = np.zeros(2), np.zeros(2)  # at rest: k = 0 nowhere, the closed form
        remaining = (1e-3, 0.05, 0.2, 0.5, float(rng.uniform(1e-6, 0.7)))[i % 5]
        limits = SwingLimits() if i % 3 else SwingLimits(float(rng.uniform(0.1, 5.0)),
                                                         float(rng.uniform(1.0, 80.0)))
        lo, hi = reachable_box(p, v, a, remaining, limits)
        want_lo, want_hi = _box_one_at_a_time(p, v, a, remaining, limits)
        np.testing.assert_array_equal(lo, want_lo)
        np.testing.assert_array_equal(hi, want_hi)
        np.testing.assert_array_equal(_grid(remaining, 24), np.linspace(0.0, remaining, 25))
