"""`pushsim bench sim` runs and writes its JSON (a smoke test: no timing is asserted)."""

from __future__ import annotations

import json

import pytest

from pushsim.sim.cli import main


def test_bench_sim_writes_the_loop_against_bare_physics(tmp_path):
    out = tmp_path / "bench.json"
    assert main(["bench", "sim", "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    assert not r["fell"]
    assert 0.0 < r["rtf"] < r["physics_rtf"]  # the loop costs more than its physics
    assert r["ratio"] == pytest.approx(r["rtf"] / r["physics_rtf"], abs=1e-3)
    assert 0.0 < r["tick_ms"]["median"] <= r["tick_ms"]["p99"] <= r["tick_ms"]["max"]
    assert r["planner_wait_ms"]["total"] > 0.0  # lockstep: the first plan is waited for
    assert r["loop_s"] + r["log_s"] == pytest.approx(r["wall_time_s"], abs=0.02)
