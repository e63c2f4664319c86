"""Push-recovery maps (pushsim map): cells against `pushsim capability` and the closed-form
bounds, the backends agree, an interrupted map resumes, bad input is refused."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pushsim.sim.cli import main
from pushsim.sim.config.scenario import load_scenario
from pushsim.sim.experiments.capability import capability
from pushsim.sim.experiments.pushmap import Cell, make_map, swing_side_name, tasks_for
from pushsim.sim.outputs.folder import MAP_MARKER

pytestmark = pytest.mark.slow  # runs of the two-LIP model and maps: not in the fast tier

SCENARIO = load_scenario("walk_in_place")
PUSHSIM = str(Path(sys.executable).parent / "pushsim")
SMALL = dict(directions=2, phases=("ss_start",), tol=2.0)


def _cells(result) -> list[dict]:
    return [{k: v for k, v in c.items() if k != "wall_time"} for c in result.cells]


@pytest.fixture(scope="module")
def lip_map(tmp_path_factory):
    """A 4-direction LIP map at two phases (tol 2 N*s, to keep CI short)."""
    out = tmp_path_factory.mktemp("lipmap")
    return make_map(SCENARIO, "lip", directions=4, phases=("ds", "ss_start"), tol=2.0,
                    jobs=2, out=out)


def test_forward_cell_agrees_with_capability(lip_map):
    """The map's probes (from a snapshot, stopped when settled) against full runs."""
    forward = lip_map.cell("ss_start", 0.0)
    cap = capability("lip", (1.0, 0.0, 0.0), tol=2.0)
    assert abs(forward["survived"] - cap.survived) <= 2.0
    assert forward["name"] == "forward" and forward["status"] == "done"


def test_no_lip_cell_exceeds_its_bound(lip_map):
    for c in lip_map.cells:
        bound = c["lip_bound"]
        assert bound["no_step"] <= bound["one_step"] <= bound["steps"]
        assert c["survived"] <= bound["steps"], c
        # the planner steps: beyond what the ZMP alone can do, in every direction
        assert c["survived"] > 0.5 * bound["no_step"], c
    assert lip_map.meta["failed_cells"] == []


def test_a_cell_runs_again_as_recorded(lip_map):
    """map.json holds the exact impulses, time and direction: probed again from a fresh
    snapshot, the survived one survives and the failed one falls (near the robot's limit
    1e-5 N*s can flip a verdict, so nothing is rounded)."""
    from pushsim.sim.config.scenario import Push
    from pushsim.sim.experiments.probe import PUSH_DURATION, LipSnapshot
    from pushsim.sim.experiments.pushmap import probe_scenario

    c = lip_map.cell("ss_start", 90.0)
    snap = LipSnapshot(probe_scenario(SCENARIO), "full", c["t"])
    for impulse, survives in ((c["survived"], True), (c["failed"], False)):
        push = Push(t=c["t"], impulse=impulse, duration=PUSH_DURATION, direction=c["direction"])
        assert snap.probe(push) is survives
    assert [c["survived"], True] in c["probes"] and [c["failed"], False] in c["probes"]


def test_directions_are_named_against_the_swinging_foot():
    assert swing_side_name(SCENARIO, 0.0) == "forward"
    assert swing_side_name(SCENARIO, 90.0) == "toward the swing side (left)"  # left swings
    assert swing_side_name(SCENARIO, 270.0) == "toward the stance side (right)"
    right_first = SCENARIO.replace(gait={**SCENARIO.gait.model_dump(), "first_swing": "right"})
    assert swing_side_name(right_first, 90.0) == "toward the stance side (left)"


def test_tasks_keep_a_phase_together_when_workers_are_few():
    cells = [Cell(p, a) for p in ("ds", "ss_mid") for a in (0.0, 90.0, 180.0, 270.0)]
    assert tasks_for(cells, 2, ("ds", "ss_mid")) == [("ds", [0.0, 90.0, 180.0, 270.0]),
                                                      ("ss_mid", [0.0, 90.0, 180.0, 270.0])]
    assert len(tasks_for(cells, 8, ("ds", "ss_mid"))) == 8


@pytest.fixture(scope="module")
def small_local(tmp_path_factory):
    return make_map(SCENARIO, "lip", jobs=2, out=tmp_path_factory.mktemp("local"), **SMALL)


def test_ray_backend_gives_the_same_cells(small_local, tmp_path):
    pytest.importorskip("ray")
    on_ray = make_map(SCENARIO, "lip", jobs=2, backend="ray", out=tmp_path, **SMALL)
    assert _cells(on_ray) == _cells(small_local)


def _map(out, jobs: int) -> list[str]:
    """``pushsim map`` as ``lip_map`` makes it (the two-LIP model, walk_in_place)."""
    return [PUSHSIM, "map", "--directions", "4", "--phases", "ds,ss_start", "--tol", "2",
            "--jobs", str(jobs), "--out", str(out)]


def _start(out, jobs: int, cells: int) -> subprocess.Popen:
    """The map in its own process group, once ``cells`` cells are cached."""
    proc = subprocess.Popen(_map(out, jobs), start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and len(list((out / "cells").glob("*.json"))) < cells:
        time.sleep(0.01)  # a two-LIP cell takes about a second
    assert proc.poll() is None, proc.communicate()
    return proc


def _gone(group: int) -> bool:
    """Whether every process of the group (the map, its workers, its queue) has ended."""
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.killpg(group, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


def test_a_map_stopped_by_ctrl_c_says_what_it_kept_and_resumes_to_the_bit(lip_map, tmp_path):
    """A real SIGINT to the process group (as Ctrl-C sends it) after two cells, on two
    workers; run again on one worker, which groups the cells into other tasks: the map is
    ``lip_map`` (uninterrupted, two workers) cell for cell."""
    out = tmp_path / "map"
    proc = _start(out, jobs=2, cells=2)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err
    assert _gone(proc.pid)  # its workers stopped too
    kept = len(list((out / "cells").glob("*.json")))
    assert err.strip().splitlines()[-1] == (
        f"interrupted: cells kept: {kept} of 8 of the two-LIP map in {out / 'cells'}; "
        "run the same command again to resume")
    assert (out / MAP_MARKER).is_file() and not (out / "map.json").exists()
    assert 2 <= kept < 8
    assert main(_map(out, jobs=1)[1:]) == 0  # again: the kept cells from the cache
    doc = json.loads((out / "map.json").read_text())
    assert doc["cells_from_cache"] == kept and not (out / MAP_MARKER).exists()
    assert [{k: v for k, v in c.items() if k != "wall_time"} for c in doc["cells"]] == \
        _cells(lip_map)


def test_a_second_map_into_a_folder_being_written_is_refused_and_sigterm_ends_the_first(
        tmp_path, capsys):
    out = tmp_path / "map"
    proc = _start(out, jobs=1, cells=1)
    assert main(_map(out, jobs=1)[1:]) == 2
    refused = capsys.readouterr().err
    assert "another run is writing it" in refused and f"pushsim map, pid {proc.pid}" in refused
    os.killpg(proc.pid, signal.SIGTERM)  # to the group: the workers and queue ignore it
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("interrupted: cells kept: ")
    assert _gone(proc.pid) and (out / MAP_MARKER).is_file()


def test_a_cell_is_the_same_whichever_cells_its_task_holds(lip_map):
    """A cell's bisection starts from its own bound: computed alone it is the cell its
    four-direction task made."""
    from pushsim.sim.experiments.pushmap import run_task

    alone = run_task(SCENARIO, "lip", "full", "ss_start", [180.0], 2.0, body=None)
    assert {k: v for k, v in alone[0].items() if k != "wall_time"} == \
        {k: v for k, v in lip_map.cell("ss_start", 180.0).items() if k != "wall_time"}


@pytest.mark.parametrize(("args", "message"), [
    (["--phases", "ss_early"], "unknown phase 'ss_early'"),
    (["--directions", "0"], "--directions: must be 1 to 360"),
    (["--directions", "100000"], "--directions: must be 1 to 360"),
    (["--tol", "0"], "--tol: must be a finite number in [0.01, 50]"),
    (["--tol", "1e-9"], "--tol: must be a finite number in [0.01, 50]"),
    (["--json", "/nonexistent/m.json"], "--json /nonexistent/m.json: no folder"),
    (["--jobs", "0"], "--jobs: must be >= 1"),
    (["--body", "nosuch"], "--body: no robot body 'nosuch'"),
    (["--backend", "ray", "--address", "127.0.0.1:1"], "cannot reach a Ray cluster"),
])
def test_bad_input_is_refused_and_nothing_written(args, message, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["map", *args, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_ray_backend_without_ray_names_the_extra(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if not installed
    out = tmp_path / "out"
    assert main(["map", "--backend", "ray", "--out", str(out)]) == 2
    assert 'pip install "pushsim[cluster]"' in capsys.readouterr().err
    assert not out.exists()


def test_regimes_bracket_the_response_thresholds(tmp_path):
    """The none -> zmp and zmp -> footstep thresholds of the forward cell, below its
    capability, each bracket holding the response change."""
    m = make_map(SCENARIO, "lip", directions=1, phases=("ss_start",), tol=2.0, jobs=1,
                 out=tmp_path, regimes=True)
    cell = m.cells[0]
    zmp, step = cell["thresholds"]["none_to_zmp"], cell["thresholds"]["zmp_to_footstep"]
    assert 0.0 < zmp[0] < zmp[1] <= step[0] < step[1] <= cell["survived"]
    assert zmp[1] - zmp[0] <= 2.0 and step[1] - step[0] <= 2.0
    seen = dict((j, r) for j, r in cell["threshold_probes"])
    assert seen[zmp[1]] in ("zmp", "footstep") and seen[step[1]] == "footstep"


def test_a_task_whose_worker_dies_is_retried_once_then_marked_failed(small_local, tmp_path,
                                                                     monkeypatch):
    from pushsim.sim.experiments.backends import FAULT_ENV

    monkeypatch.setenv(FAULT_ENV, f"once:{tmp_path / 'died'}")  # the first worker dies
    retried = make_map(SCENARIO, "lip", jobs=1, out=tmp_path / "a", **SMALL)
    assert (tmp_path / "died").exists() and retried.meta["failed_cells"] == []
    assert _cells(retried) == _cells(small_local)
    monkeypatch.setenv(FAULT_ENV, "always")  # every worker dies: after one retry, failed
    failed = make_map(SCENARIO, "lip", jobs=1, out=tmp_path / "b", **SMALL)
    assert failed.meta["failed_cells"] == [["ss_start", 0.0], ["ss_start", 180.0]]
    assert all(c["status"] == "failed" and "worker died" in c["reason"] for c in failed.cells)


def test_the_pushed_body_reaches_every_probe_and_the_cache_key(monkeypatch):
    """--body pelvis: each probe's push acts on the pelvis; the cell is cached apart."""
    from pushsim.sim.experiments import pushmap
    from pushsim.sim.experiments.pushmap import cell_key, code_version, run_task

    bodies = []
    real = pushmap.snapshot

    def recording(*args, **kwargs):
        snap = real(*args, **kwargs)
        probe = snap.probe

        def spy(push):
            bodies.append(push.body)
            return probe(push)
        snap.probe = spy
        return snap

    monkeypatch.setattr(pushmap, "snapshot", recording)
    cells = run_task(SCENARIO, "lip", "full", "ss_start", [0.0], 4.0, body="pelvis")
    assert bodies and set(bodies) == {"pelvis"} and cells[0]["survived"] > 0
    v, c = code_version(), Cell("ss_start", 0.0)
    assert cell_key(v, SCENARIO, "lip", "full", c, 1.0) == \
        cell_key(v, SCENARIO, "lip", "full", c, 1.0, body="torso")  # old caches stay valid
    assert cell_key(v, SCENARIO, "lip", "full", c, 1.0, body="pelvis") != \
        cell_key(v, SCENARIO, "lip", "full", c, 1.0)


def test_the_lip_map_at_the_torsos_height_is_the_point_mass_map_over_the_gain(tmp_path):
    """The two-LIP model pushed at the torso's height (the robot's maps' like for like)
    survives 1 / gain of what it does pushed at its point mass, bounds too; the robot /
    LIP ratios and their figure are written."""
    from pushsim.sim.experiments.pushmap import ratios, write_map
    from pushsim.sim.plants.lip import LipParams

    gain = LipParams(at_body=True).push_gain("torso")
    point = make_map(SCENARIO, "lip", jobs=1, out=tmp_path, **SMALL)
    at = make_map(SCENARIO, "lip", jobs=1, out=tmp_path, body="torso", **SMALL)
    assert at.meta["push"]["at"] == "body height" and point.meta["push"]["at"] == "point mass"
    for p, a in zip(point.cells, at.cells, strict=True):
        # the true thresholds T and T / gain lie in each bracket: the brackets overlap
        assert a["survived"] * gain <= p["failed"] + 1e-9 and p["survived"] <= \
            a["failed"] * gain + 1e-9, (p, a)
        assert a["survived"] < p["survived"]
        assert a["lip_bound"]["steps"] * gain == pytest.approx(p["lip_bound"]["steps"],
                                                               abs=0.01)
    r = ratios(at, point)
    assert r["n"] == 2 and 0.7 < r["min"] <= r["max"] < 0.8  # 1 / 1.33, to the brackets
    write_map(at, tmp_path / "out", point, at)
    doc = json.loads((tmp_path / "out" / "map.json").read_text())
    assert set(doc["robot_over_lip"]) == {"point_mass", "at_body"}
    assert doc["robot_over_lip"]["at_body"]["min"] == 1.0
    assert (tmp_path / "out" / "map_lip_ratio.png").stat().st_size > 10_000


def test_the_lip_in_the_robots_soles_plans_there_and_the_margins_shape_its_map():
    """``lip_like`` "margins": the two-LIP model plans in soles shrunk by the robot's plan margin
    (3 cm, 5 mm as the fallback) and saturates its modified ZMP 5 mm inside, as the
    whole-body loop does. Pushed toward the stance side early in single support it survives
    less (brackets apart; on the 8-direction map 15.0 -> 11.7 N·s; diagonally toward the
    swing side late in single support the margins raise it, 41.5 -> 44.2, the lab notebook). The
    cells are cached apart."""
    from pushsim.planner.support import Sole
    from pushsim.sim.config.controller import WholeBodyParams
    from pushsim.sim.experiments.probe import LipSnapshot
    from pushsim.sim.experiments.pushmap import cell_key, code_version, run_task

    wb = WholeBodyParams()
    snap = LipSnapshot(SCENARIO, "full", 2.0, like=("margins",))
    assert snap.opts.sole == Sole(margin=wb.plan_margin)
    assert snap.opts.fallback_sole == Sole(margin=wb.fallback_margin)
    assert snap.sole == Sole(margin=wb.stab_margin)
    assert LipSnapshot(SCENARIO, "full", 2.0).sole == Sole()

    short = SCENARIO.replace(gait={"steps": 12}, duration=11.0)  # pushed in step 6

    def cell(phase, angle, margins):
        c, = run_task(short, "lip", "full", phase, [angle], 1.0, body="torso",
                      lip_like=("margins",) if margins else ())
        return c

    full, robot = cell("ss_start", 270.0, False), cell("ss_start", 270.0, True)
    assert robot["failed"] < full["survived"]
    v, c = code_version(), Cell("ss_start", 0.0)
    assert cell_key(v, SCENARIO, "lip", "full", c, 1.0, body="lip at torso") != \
        cell_key(v, SCENARIO, "lip", "full", c, 1.0, body="lip at torso, the robot's margins")


def test_the_lip_with_the_robots_plan_delay_applies_each_plan_a_period_late():
    """``lip_like`` "delay": the two-LIP model's plans are pipelined as the robot's planner
    process's (asked for at t, applied from t + 10 ms), in the snapshot and in each probe's
    fork; without it each plan is applied when asked for. Late in single support the delay
    costs the LIP pushes (brackets apart; on the 8-direction map, on the spot, 45° late in
    single support 41.5 -> 37.8 N·s). An unknown setting is refused."""
    from pushsim.sim.experiments.probe import LipSnapshot
    from pushsim.sim.experiments.pushmap import run_task
    from pushsim.sim.robot.walker import REPLAN_PERIOD

    snap = LipSnapshot(SCENARIO, "full", 2.0, like=("delay",))
    fork = snap._fork()
    assert fork._client is not None and fork.plan_delay == REPLAN_PERIOD
    assert LipSnapshot(SCENARIO, "full", 2.0)._fork()._client is None
    with pytest.raises(ValueError, match="lip_like"):
        LipSnapshot(SCENARIO, "full", 2.0, like=("latency",))
    short = SCENARIO.replace(gait={"steps": 12}, duration=11.0)  # pushed in step 6
    at_once, late = (run_task(short, "lip", "full", "ss_late", [45.0], 1.0, body="torso",
                              lip_like=like)[0] for like in ((), ("delay",)))
    assert late["failed"] < at_once["survived"]


def test_the_legs_momentum_is_the_iks_and_slows_the_lips_fall_sideways():
    """``lip_like`` "legs" (pushsim.sim.plants.lip.LegMomentum): the constants are what the
    whole-body IK gives, per m/s of the swing foot's velocity (stance foot, CoM and trunk
    held) and of the CoM's (feet and trunk held), for a swing foot from 0.15 m behind to
    0.15 m ahead of the stance foot, to 10 %. With them, the two-LIP model's legs carry
    that momentum: pushed toward the stance side at the start of single support, the
    legs turning against the CoM's motion slow its fall, and 16.5 N·s that the massless
    model does not survive, it does (on the 8-direction map on the spot 15.0 -> 17.0
    N·s, the lab notebook)."""
    import copy

    import numpy as np

    from pushsim.sim.config.scenario import Push
    from pushsim.sim.experiments.probe import LipSnapshot
    from pushsim.sim.experiments.pushmap import heading_direction, phase_time, probe_scenario
    from pushsim.sim.plants.lip import LEG_MOMENTUM_COM, LEG_MOMENTUM_SWING
    from pushsim.sim.robot.ik import DT_IK, WholeBodyIK

    measured = []  # (swing vx -> L_y, swing vy -> L_x, CoM vx -> L_y, CoM vy -> L_x)
    for x in (-0.15, 0.0, 0.15):
        ik = WholeBodyIK()
        feet = {"left": (np.array([x, 0.09, 0.03]), 0.0, 0.0, 0.0),
                "right": (np.array([0.0, -0.09, 0.0]), 0.0, 0.0, 0.0)}
        com = np.array([0.0, -0.04])
        for _ in range(300):
            ik.solve(com, feet, 0.0, DT_IK)
        row = []
        for k, (foot, com_v) in enumerate((((1, 0), (0, 0)), ((0, 1), (0, 0)),
                                            ((0, 0), (1, 0)), ((0, 0), (0, 1)))):
            moved = copy.deepcopy(ik)
            moved.solve(com, feet, 0.0, DT_IK)
            before = moved.angular_momentum[:2].copy()
            f = dict(feet, left=(feet["left"][0] + np.r_[foot, 0.0] * DT_IK, 0.0, 0.0, 0.0))
            moved.solve(com + np.array(com_v) * DT_IK, f, 0.0, DT_IK)
            row.append((moved.angular_momentum[:2] - before)[1 - k % 2])
        measured.append(row)
    lo, hi = np.min(measured, axis=0), np.max(measured, axis=0)
    for k, c in enumerate((*LEG_MOMENTUM_SWING, *LEG_MOMENTUM_COM)):
        assert np.sign(c) == np.sign(lo[k]) == np.sign(hi[k]), (k, c, lo[k], hi[k])
        small, large = sorted((abs(lo[k]), abs(hi[k])))
        assert small / 1.1 <= abs(c) <= large * 1.1, (k, c, lo[k], hi[k])

    short = SCENARIO.replace(gait={"steps": 12}, duration=11.0)  # pushed in step 6
    t = phase_time(short, 6, "ss_start")
    survived = []
    for like in ((), ("legs",)):
        snap = LipSnapshot(probe_scenario(short), "full", t, True, like)
        assert (snap.legs is not None) == bool(like)
        direction = heading_direction(snap.state()[2], 270.0)
        survived.append(snap.probe(Push(t=t, impulse=16.5, duration=0.05, direction=direction,
                                        body="torso")))
    assert survived == [False, True]


def test_a_constant_profile_map_is_bounded_by_its_own_factor_and_cached_apart(
        small_local, tmp_path, capsys):
    """--profile constant: every probe is a constant push, each cell under the two-LIP
    bound of a constant push (planner.limits.constant_factor), in a cache of its own."""
    from pushsim.planner.limits import constant_factor, half_sine_factor
    from pushsim.sim.experiments import pushmap

    out = tmp_path / "map"
    assert main(["map", "--directions", "2", "--phases", "ss_start", "--tol", "2",
                 "--profile", "constant", "--jobs", "1", "--out", str(out)]) == 0
    doc = json.loads((out / "map.json").read_text())
    assert doc["push"]["profile"] == "constant" and doc["cells_from_cache"] == 0
    from pushsim.sim.plants.lip import LipParams

    omega = LipParams().omega
    for cell, sine in zip(doc["cells"], small_local.cells, strict=True):
        assert cell["survived"] <= cell["lip_bound"]["steps"] and cell["survived"] > 0
        # the bounds differ by the two profiles' factors alone (same snapshot, same kick)
        ratio = sine["lip_bound"]["steps"] / cell["lip_bound"]["steps"]
        assert ratio == pytest.approx(constant_factor(0.05, omega)
                                      / half_sine_factor(0.05, omega), rel=1e-3)
    seen = []
    real = pushmap.Push

    def spy(**kw):
        seen.append(kw.get("profile"))
        return real(**kw)

    import unittest.mock

    with unittest.mock.patch.object(pushmap, "Push", spy):
        pushmap.run_task(SCENARIO, "lip", "full", "ss_start", [0.0], 4.0, body=None,
                         profile="constant")
    assert seen and set(seen) == {"constant"}
