"""`pushsim bench sim` and `pushsim bench planner` run and write their JSON (smoke tests: no
timing is asserted)."""

from __future__ import annotations

import json

import pytest

from pushsim.sim.cli import main

pytestmark = pytest.mark.slow  # whole-body runs: not in the fast tier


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


def test_bench_planner_writes_both_runs_and_the_walking_push(tmp_path):
    """The planner benchmark's JSON: the re-plans on the spot and walking, a
    strong push while walking among them, every failure accounted for (timings
    reported, not asserted)."""
    out = tmp_path / "planner.json"
    assert main(["bench", "planner", "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    walking = r["walking"]
    assert not r["fell"] and not walking["fell"] and r["solver"] == "daqp"
    assert max(walking["impulses"]) >= 20.0 and walking["speed"] == pytest.approx(0.3)
    assert r["replans"] > walking["replans"] > 1000
    for part in (r, walking):
        for key in ("qp_solve_ms", "cycle_ms"):
            assert 0.0 < part[key]["median"] <= part[key]["p99"] <= part[key]["max"]
        assert 1 <= part["iterations"]["max"]
    assert r["failures"] == r["relaxed"] + r["kept_previous"] >= walking["failures"]


def test_the_planner_bench_runs_in_a_worker_on_one_blas_thread(monkeypatch):
    """The LIP runs of ``bench planner`` go to a spawned worker whose BLAS pools have one
    thread (as the planner process's), whatever the caller's; the caller's are kept."""
    import os

    from pushsim.sim.experiments.bench import on_one_blas_thread

    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    assert on_one_blas_thread(os.getenv, "OPENBLAS_NUM_THREADS") == "1"
    assert on_one_blas_thread(os.getenv, "OMP_NUM_THREADS") == "1"
    assert os.environ["OPENBLAS_NUM_THREADS"] == "2"
