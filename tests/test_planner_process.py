"""The planner process: a fork of it plans exactly like the original."""

from __future__ import annotations

import os

import numpy as np
import pytest

from pushsim.sim.config.gait import options_of, timing_of
from pushsim.sim.config.resources import SCENARIO_DIR
from pushsim.sim.config.scenario import load_scenario
from pushsim.sim.planning.planner_process import PlannerClient
from pushsim.sim.robot.walker import Walker


@pytest.fixture(scope="module")
def requests_and_setup():
    """Requests a walk in place sends, one per 10 ms over 2 s, and its timing/options."""
    sc = load_scenario(SCENARIO_DIR / "walk_in_place.toml")
    timing = timing_of(sc)
    opts = options_of(sc, np.sqrt(9.81 / 0.871))
    walker = Walker(timing, opts, 3.36)
    reqs = []
    for k in range(2000):
        t = 1e-3 * k
        walker.tick(t)
        walker.advance(np.array([0.002 * np.sin(7.0 * t), 0.0]), 1e-3)  # some virtual ZMP
        if k % 10 == 5:
            reqs.append(walker.request(t))
    return timing, opts, reqs


def _same(a, b) -> bool:
    """Plans equal bit for bit, apart from their wall-clock times."""
    return (a.t0 == b.t0 and a.status == b.status and a.iterations == b.iterations
            and np.array_equal(a.w, b.w) and np.array_equal(a.delta, b.delta)
            and np.array_equal(a.durations, b.durations) and a.footsteps == b.footsteps)


def test_a_forked_planner_answers_bit_for_bit_like_the_original(requests_and_setup):
    timing, opts, reqs = requests_and_setup
    run = PlannerClient(timing, opts, "lockstep")
    try:
        for req in reqs[:100]:  # warm starts, duals, cached solvers, adaptive rho build up
            run.plan(req)
        run.submit(reqs[100])  # a request in flight when the fork is made
        twin = run.fork()
        try:
            assert _same(run.collect(), twin.collect())
            fresh = PlannerClient(timing, opts, "inprocess")
            differs = 0
            for req in reqs[101:]:
                a, b = run.plan(req), twin.plan(req)
                assert _same(a, b)
                differs += not _same(a, fresh.plan(req))
            assert differs > 0  # the reason to fork: a fresh planner's history is not the run's
        finally:
            twin.close()
        assert run.plan(reqs[-1]) is not None  # the original still serves after the copy left
        assert run.faults == 0 and twin.faults == 0
    finally:
        run.close()


def test_fork_needs_lockstep(requests_and_setup):
    timing, opts, _ = requests_and_setup
    with pytest.raises(ValueError, match="fork needs the lockstep planner, not 'inprocess'"):
        PlannerClient(timing, opts, "inprocess").fork()


def test_the_next_run_resets_a_finished_runs_process_and_plans_as_a_new_one(
        requests_and_setup):
    """A lockstep client hands its process back when it closes, even with a reply unread;
    the next client of this process resets it instead of spawning one, and plans bit for
    bit as a planner that never planned before."""
    timing, opts, reqs = requests_and_setup
    first = PlannerClient(timing, opts, "lockstep")
    for req in reqs[:50]:
        first.plan(req)
    first.submit(reqs[50])  # the run ends with a re-plan in flight
    pid = first.process.pid
    first.close()
    second = PlannerClient(timing, opts, "lockstep")
    try:
        assert second.process.pid == pid
        fresh = PlannerClient(timing, opts, "inprocess")
        for req in reqs[:120]:
            assert _same(second.plan(req), fresh.plan(req))
        assert second.faults == 0
    finally:
        second.close()


def test_the_planner_process_plans_on_one_blas_thread(requests_and_setup, monkeypatch):
    """OpenBLAS's idle pool threads spin between the planner's small products: the
    process is started with single-threaded BLAS, and the caller's environment is left
    as it was."""
    timing, opts, reqs = requests_and_setup
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    client = PlannerClient(timing, opts, "lockstep")
    try:
        assert client.plan(reqs[0]) is not None
        pid = client.process.pid
        env = dict(v.split("=", 1) for v in
                   open(f"/proc/{pid}/environ", "rb").read().decode().split("\0") if "=" in v)
        assert env["OPENBLAS_NUM_THREADS"] == "1" and env["OMP_NUM_THREADS"] == "1"
        assert len(os.listdir(f"/proc/{pid}/task")) == 1  # no BLAS pool (with one: 3 here)
    finally:
        client.close()
    assert os.environ["OPENBLAS_NUM_THREADS"] == "2" and "OMP_NUM_THREADS" not in os.environ


def test_the_planner_process_collects_its_garbage_after_a_plan_is_sent():
    """Automatic collection is off in the planner process (a full one inside a cycle
    took tens of ms); what it would have freed is freed after each plan is sent."""
    import gc
    import weakref

    from pushsim.sim.planning import planner_process as pp

    class Node:
        pass

    was = gc.isenabled()
    gc.disable()
    try:
        gc.collect()
        node = Node()
        node.me = node  # a cycle: only the collector frees it
        gone = weakref.ref(node)
        del node
        pp._collect_after_send(1)  # few new objects: nothing yet
        assert gone() is not None
        pp._collect_after_send(pp.GC_FULL)  # the full collection, every GC_FULL plans
        assert gone() is None
        node = Node()
        node.me = node
        gone = weakref.ref(node)
        del node
        kept = [[i] for i in range(2 * pp.GC_YOUNG)]  # new objects past the young threshold
        pp._collect_after_send(2)
        assert gone() is None and len(kept) == 2 * pp.GC_YOUNG
    finally:
        if was:
            gc.enable()


@pytest.mark.slow
def test_realtime_counts_the_ticks_that_start_late(monkeypatch):
    """--planner realtime paces the loop to the wall clock and counts late ticks: a 40 ms
    stall of one control tick makes the ticks after it late until the loop catches up
    (the wall clock starts after the first tick, which waits for the planner process's
    first plan); lockstep paces nothing and reports None."""
    import time

    from pushsim.sim.outputs.summary import late_ticks
    from pushsim.sim.plants.wholebody import run_mujoco
    from pushsim.sim.robot.controller import Controller

    sc = load_scenario(SCENARIO_DIR / "stand.toml").replace(duration=1.0)
    real = Controller.step
    stalled = []

    def step(self, t, data, dt):
        if t >= 0.5 and not stalled:
            stalled.append(t)
            time.sleep(0.04)
        return real(self, t, data, dt)

    monkeypatch.setattr(Controller, "step", step)
    run = run_mujoco(sc, planner_mode="realtime", shadows=False)
    late = late_ticks(run.wholebody)
    assert late is not None and late["ticks"] == len(run.trace.t) == 500
    assert late["worst_ms"] >= 38.0  # the tick after the stall started 40 ms late
    assert late["late_ticks"] >= 1 and 0.0 < late["late_share"] < 1.0
    behind = run.wholebody.behind_ms
    k = int(round(stalled[0] / 0.002))
    assert behind[k + 1] >= 38.0 and behind[k + 1] >= behind[k] + 38.0  # the stalled one's
    # successor (a loaded machine may make others late too)
    assert run.wall_time >= 0.99  # paced: a second simulated took a second or more
    assert late_ticks(run_mujoco(sc, shadows=False).wholebody) is None


@pytest.mark.slow
def test_realtime_applies_a_plan_the_tick_it_arrives_and_survives_a_killed_planner():
    """Realtime: plans are applied as they arrive (latency about one planner cycle, not a
    10 ms re-plan period); a planner process killed mid-run is found, restarted and
    counted, and the robot stands on."""
    from pushsim.sim.plants.wholebody import run_mujoco

    sc = load_scenario(SCENARIO_DIR / "walk_in_place.toml")
    sc = sc.replace(duration=3.0, gait=sc.gait.model_copy(update={"steps": 2}))
    run = run_mujoco(sc, planner_mode="realtime", shadows=False)
    assert len(run.wholebody.latency_ms) > 100
    # applied before the next re-plan was due (10 ms after the request): on arrival
    early = [t < rec.t0 + 0.010 - 1e-9 for t, rec in run.trace.plans]
    assert np.mean(early) > 0.1
    killed = run_mujoco(sc, planner_mode="realtime", shadows=False, fault_at=1.5)
    assert killed.wholebody.planner_faults >= 1 and killed.wholebody.planner_restarts >= 1
    assert not killed.fell


def test_a_bug_in_the_planner_process_is_one_line_and_a_saved_traceback(monkeypatch, capsys):
    """An exception inside a plan ends the process's loop (the client restarts it) with one
    line naming the saved traceback, not a traceback printed over the run's output."""
    import gc
    import re
    import signal
    from multiprocessing import Pipe
    from pathlib import Path

    from pushsim.sim.planning import planner_process

    class Broken:
        def __init__(self, timing, options):
            pass

        def plan(self, req):
            raise ZeroDivisionError("a planted bug")

    monkeypatch.setattr(planner_process, "Planner", Broken)
    ours, theirs = Pipe()
    ours.send("a request")
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGCHLD)}
    try:
        planner_process._serve(theirs, None, None)  # returns: nothing reached the pipe
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)
        gc.enable()
    assert not ours.poll()
    line = capsys.readouterr().err.strip()
    assert line.startswith("planner process: a bug in pushsim (ZeroDivisionError: a planted bug)")
    saved = Path(re.search(r"report it with (\S+);", line).group(1))
    text = saved.read_text(encoding="utf-8")
    saved.unlink()
    assert "the planner process" in text and "in plan" in text and "Traceback" in text
