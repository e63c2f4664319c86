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


def test_a_clock_without_retimes_is_the_fixed_clock_to_the_bit():
    """The re-timable clock changes nothing until a step is re-timed: every phase time is
    the fixed clock's expression, bit for bit (lockstep runs stay what they were)."""
    tm = Timing(steps=30)
    for k in range(30):
        t0 = tm.start + k * tm.step_time
        assert tm.phase(k, "ds")[2:4] == (t0, t0 + tm.double_support_time)
        assert tm.phase(k, "ss")[2:4] == (t0 + tm.double_support_time, t0 + tm.step_time)
        assert tm.step_start(k) == t0
        assert tm.phase_at(t0 + 0.3) == tm.phase(k, "ss")


def test_a_retimed_step_moves_every_later_phase_by_the_difference():
    """Step 4's single support 0.35 s instead of 0.5 and step 5's double support 0.15 s
    instead of 0.25: step 4 ends 0.15 s early, step 5's single support starts 0.25 s
    early, and so does every later phase; the sides do not change."""
    tm = Timing(steps=12)
    rt = tm.retimed(4, 0.35, 0.15)
    assert rt.single_support(4) == 0.35 and rt.double_support(5) == 0.15
    assert rt.single_support(5) == tm.single_support_time and rt.double_support(4) == 0.25
    for k in range(5):
        assert rt.phase(k, "ds") == tm.phase(k, "ds")
    assert rt.phase(4, "ss").t1 == pytest.approx(tm.phase(4, "ss").t1 - 0.15)
    assert rt.phase(5, "ds").t1 - rt.phase(5, "ds").t0 == pytest.approx(0.15)
    for k in range(6, 13):
        for kind in ("ds", "ss"):
            a, b = rt.phase(k, kind), tm.phase(k, kind)
            assert (a.kind, a.step, a.stance) == (b.kind, b.step, b.stance)
            assert a.t0 == pytest.approx(b.t0 - 0.25)
            if math.isfinite(b.t1):
                assert a.t1 == pytest.approx(b.t1 - 0.25)


@pytest.mark.parametrize("retimes", [[(4, 0.35, 0.15)], [(2, 0.9, 0.1), (3, 0.3, 0.4)],
                                     [(0, 1.0, 0.1), (7, 0.3, 0.1)]])
def test_a_retimed_clock_chains_and_finds_its_phases(retimes):
    """Each phase ends where the next starts, exactly, and phase_at(t) is the phase whose
    [t0, t1) holds t, at every 1 ms over the whole gait."""
    tm = Timing(steps=10)
    for r in retimes:
        tm = tm.retimed(*r)
    ph, chain = tm.phase_at(0.0), []
    while ph is not None:
        chain.append(ph)
        nxt = tm.next_phase(ph)
        if nxt is not None:
            assert nxt.t0 == ph.t1
        ph = nxt
    assert [p.kind for p in chain] == ["stand"] + ["ds", "ss"] * 10 + ["ds", "stand"]
    for i in range(int(chain[-1].t0 * 1000) + 500):
        t = i * 1e-3
        found = tm.phase_at(t)
        assert found.t0 <= t < found.t1 and found in chain


def test_retiming_a_step_again_replaces_it_and_bad_lengths_are_refused():
    tm = Timing().retimed(3, 0.3, 0.1).retimed(3, 0.6, 0.2)
    assert len(tm.retimes) == 1 and tm.single_support(3) == 0.6
    for bad in (0.0, -0.1, math.inf, math.nan):
        with pytest.raises(ValueError, match="step 3"):
            Timing().retimed(3, bad, 0.1)
        with pytest.raises(ValueError, match="next_double_support"):
            Timing().retimed(3, 0.3, bad)
