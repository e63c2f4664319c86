"""Gait clock and the heuristic conversion command -> footsteps (planner/gait.py)."""

from __future__ import annotations

import math

import pytest

from pushsim.planner.gait import LEFT, RIGHT, Command, Timing
from pushsim.planner.support import Foot


def test_phases_follow_the_design_clock():
    tm = Timing()  # start 1.0, T 0.75, DS 0.25, left first
    assert tm.phase_at(0.5).kind == "stand" and tm.phase_at(0.5).step == -1
    ph = tm.phase_at(1.0)
    assert (ph.kind, ph.step, ph.stance) == ("ds", 0, RIGHT)
    ph = tm.phase_at(1.25)  # single support of step 0 starts at 1.25, left swings
    assert (ph.kind, ph.step, ph.stance, ph.t1) == ("ss", 0, RIGHT, pytest.approx(1.75))
    ph = tm.phase_at(1.25 + 0.75 * 3)
    assert (ph.kind, ph.step, ph.stance) == ("ss", 3, LEFT)
    assert tm.swing(0) == LEFT and tm.swing(1) == RIGHT


def test_phases_chain_without_gaps():
    tm = Timing(steps=3)
    ph = tm.phase_at(0.0)
    seen = []
    while ph is not None:
        seen.append((ph.kind, ph.step))
        nxt = tm.next_phase(ph)
        if nxt is not None:
            assert nxt.t0 == pytest.approx(ph.t1)
            assert tm.phase_at(nxt.t0 + 1e-6) == nxt
        ph = nxt
    assert seen == [("stand", -1), ("ds", 0), ("ss", 0), ("ds", 1), ("ss", 1), ("ds", 2),
                    ("ss", 2), ("ds", 3), ("stand", 3)]
    assert tm.phase_at(100.0).kind == "stand"


def test_heuristic_walks_at_the_commanded_velocity():
    tm = Timing(commands=(Command(0.0, vx=0.3),), steps=None)
    stance = Foot(0.0, -0.09)
    land = tm.landing(0, stance)
    assert land.x == pytest.approx(0.3 * 0.75) and land.y == pytest.approx(0.09)
    # Two steps advance each foot by 2 * vx * T: the robot walks at vx.
    nxt = tm.landing(1, land)
    assert nxt.x - stance.x == pytest.approx(2 * 0.3 * 0.75)


def test_heuristic_turns_and_keeps_a_lateral_gap():
    tm = Timing(commands=(Command(0.0, yaw_rate=0.4),))
    land = tm.landing(0, Foot(0.0, -0.09, 0.0))
    assert land.yaw == pytest.approx(0.4 * 0.75)
    assert math.hypot(land.x, land.y + 0.09) == pytest.approx(0.18)
    inward = Timing(commands=(Command(0.0, vy=-0.3),)).landing(0, Foot(0.0, -0.09))
    assert inward.y + 0.09 == pytest.approx(0.16)  # min_width, no crossing


def test_last_step_lands_beside_the_stance_foot():
    tm = Timing(steps=2, commands=(Command(0.0, vx=0.3),))
    last = tm.landing(1, Foot(0.2, 0.09))
    assert (last.x, last.y) == pytest.approx((0.2, -0.09))
