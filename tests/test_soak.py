"""The soak's one-minute version (the full one is `pushsim bench soak`, figures in the lab
notebook): no fall, memory flat, the in-place footholds hardly creeping. Tick times are
reported, not asserted (CI machines are noisy)."""

from __future__ import annotations

import math

import pytest

from pushsim.sim.experiments.soak import SHORT, mixed, soak

pytestmark = pytest.mark.slow  # whole-body runs: not in the fast tier


def test_the_mixed_soak_alternates_its_commands_and_pushes_every_ten_seconds():
    sc = mixed(300.0)
    assert [(c.vx, c.yaw_rate) for c in sc.gait.commands[:4]] == [
        (0.3, 0.0), (0.0, 0.3), (0.0, 0.0), (0.3, 0.0)]
    assert [p.t for p in sc.push[:3]] == [10.0, 20.0, 30.0] and len(sc.push) == 29
    assert len({tuple(round(d, 6) for d in p.direction) for p in sc.push}) == 8


def test_a_minute_of_soak_holds_memory_and_footholds():
    r = soak(*SHORT)["runs"]
    assert not any(x["fell"] for x in r.values()), {k: x["fall_time"] for k, x in r.items()}
    # memory: the 30 s run's peak within 10 % of the 15 s baseline's, for the run and for
    # its planner process (1.02 and 1.01 measured); within each run, RSS grows by a tenth
    # of the records accrued at most, as they go to disk (pushsim.sim.plants.spool), plus 5 MB
    assert max(r["in_place"]["peak_rss_vs_baseline"].values()) < 1.10
    for x in r.values():  # the system's figure for the two is the larger of theirs
        assert x["peak_rss_mb"]["any"] >= 0.98 * max(x["peak_rss_mb"]["run"],
                                                     x["peak_rss_mb"]["planner"])
        assert x["peak_rss_mb"]["planner"] > 50.0  # the planner process was seen
    for x in r.values():
        growth = x["rss_mb"]["last_minute_max"] - x["rss_mb"]["first_minute_max"]
        assert growth <= 0.1 * x["records_growth_mb"] + 5.0, (growth, x["records_growth_mb"])
    # on the spot, the planned footholds' mid-point creeps under a millimetre a step
    creep = r["in_place"]["foothold_creep_mm"]
    assert abs(creep["per_step_x"]) < 1.0 and math.isfinite(creep["y"])
    for x in r.values():  # tick figures reported and sane (no timing asserted)
        assert x["tick_p99_ms"]["first_minute"] > 0 and x["tick_p99_ms"]["last_minute"] > 0
