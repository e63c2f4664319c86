"""Pushes in gait terms (pushsim.sim.config.scenario.Push): ``step``/``at``/``in`` for the
time, ``dv`` for the impulse, ``profile``, ``frame``; each bounded, resolved by the scenario
once and again the same, on the same clock as the maps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushsim.sim.config.scenario import ScenarioError, load_scenario, parse_scenario
from pushsim.sim.robot.model import MASS

BASE = {"name": "terms", "model": "lip", "duration": 12.0}


def _scenario(push: dict, **top):
    return parse_scenario({**BASE, **top, "push": [push]}, "terms.toml")


def test_step_and_at_name_a_moment_of_the_gait_clock():
    g = _scenario({"t": 1.0, "impulse": 1.0}).gait  # start 1 s, 0.75 s steps, 0.25 s ds
    swing = _scenario({"step": 6, "at": 0.45, "impulse": 5.0}).push[0]
    assert swing.t == pytest.approx(1.0 + 6 * 0.75 + 0.25 + 0.45 * 0.5)
    ds = _scenario({"step": 6, "at": 0.5, "in": "double_support", "impulse": 5.0}).push[0]
    assert ds.t == pytest.approx(1.0 + 6 * 0.75 + 0.5 * 0.25)
    assert swing.t == g.time_in(6, 0.45) and ds.t == g.time_in(6, 0.5, "double_support")


def test_the_maps_phases_are_the_same_moments():
    """A map cell's push time is the push a scenario names with step and at."""
    from pushsim.sim.experiments.pushmap import PHASE_AT, phase_time

    walk = load_scenario("walk_in_place")
    for phase, (at, part) in PHASE_AT.items():
        push = walk.replace(push=[{"step": 10, "at": at, "in": part, "impulse": 5.0}]).push[0]
        assert push.t == phase_time(walk, 10, phase)  # to the bit
    assert phase_time(walk, 10, "ss_start") == walk.gait.step_start(10) + 0.25


def test_dv_is_an_impulse_of_the_robots_mass():
    push = _scenario({"t": 2.0, "dv": 0.3}).push[0]
    assert push.impulse == pytest.approx(0.3 * MASS) and push.dv == 0.3
    assert push.magnitude / MASS == pytest.approx(0.3)


def test_a_resolved_scenario_validates_again_to_the_same_pushes():
    sc = _scenario({"step": 6, "at": 0.45, "dv": 0.4, "profile": "constant",
                    "direction": [0.0, 1.0, 0.0], "frame": "heading"})
    again = sc.replace(duration=13.0)
    assert again.push == sc.push


def test_a_changed_gait_under_a_resolved_push_is_refused_not_guessed():
    sc = _scenario({"step": 6, "at": 0.45, "impulse": 5.0})
    with pytest.raises(ScenarioError, match=r"push\[0\]\.t: .* is not step 6 at 0\.45"):
        sc.replace(gait={"start": 2.0})


@pytest.mark.parametrize(("push", "says"), [
    ({"impulse": 5.0}, "give t [s], or step and at"),
    ({"step": 3, "impulse": 5.0}, "give at (0 to 1) with step"),
    ({"t": 2.0, "at": 0.5, "impulse": 5.0}, "at: only with step"),
    ({"t": 2.0, "in": "double_support", "impulse": 5.0}, "in: only with step"),
    ({"step": -1, "at": 0.5, "impulse": 5.0}, "step: must be >= 0"),
    ({"step": 12001, "at": 0.5, "impulse": 5.0}, "step: must be <= 12000"),
    ({"step": 3, "at": -0.1, "impulse": 5.0}, "at: must be >= 0"),
    ({"step": 3, "at": 1.5, "impulse": 5.0}, "at: must be <= 1"),
    ({"step": 3, "at": 0.5, "in": "flight", "impulse": 5.0},
     "in: must be 'single_support' or 'double_support'"),
    ({"step": 100, "at": 0.5, "impulse": 5.0}, "push[0].step: the push must end within the run"),
    ({"step": 3, "at": 0.5, "t": 2.0, "impulse": 5.0}, "is not step 3 at 0.5"),
    ({"t": 2.0, "dv": 0.0}, "dv: must be > 0"),
    ({"t": 2.0, "dv": 8.0}, "dv: must be <= 7"),
    ({"t": 2.0, "dv": 0.3, "peak_force": 500.0}, "not with peak_force"),
    ({"t": 2.0, "dv": 0.3, "impulse": 30.0}, "is not dv = 0.3 m/s times"),
    ({"t": 2.0, "dv": 6.0, "duration": 0.02}, "dv: 510 N*s in 0.02 s peaks at 40055 N"),
    ({"t": 2.0, "impulse": 5.0, "profile": "square"}, "profile: must be 'half_sine' or 'constant'"),
    ({"t": 2.0, "impulse": 5.0, "frame": "body"}, "frame: must be 'world' or 'heading'"),
])
def test_each_gait_term_is_refused_out_of_bounds_naming_it(push, says):
    with pytest.raises(ScenarioError) as e:
        _scenario(push)
    text = "\n".join(e.value.messages)
    assert says in text and text.startswith("terms.toml: push[0]"), text


def test_a_constant_push_gives_its_impulse_on_any_grid_its_half_sine_twin_too():
    """Sampled as the plants sample it (the physics' 1 ms, at any offset), the constant
    profile gives its impulse exactly and the half sine to 0.1 %."""
    for t0 in (2.0, 2.0003, 5.975, 7.1234567):
        const = _scenario({"t": t0, "dv": 0.3, "profile": "constant"}).push[0]
        sine = _scenario({"t": t0, "dv": 0.3}).push[0]
        assert const.magnitude == sine.magnitude == pytest.approx(0.3 * MASS)
        assert const.peak == pytest.approx(sine.peak * 2.0 / math.pi)
        grid = np.arange(0.0, 12.0, 0.001)
        given = {}
        for name, p in (("constant", const), ("half_sine", sine)):
            given[name] = sum(p.force(t)[0] for t in grid[(grid > t0 - 0.01) & (grid < t0 + 0.06)])
        assert given["constant"] * 0.001 == pytest.approx(const.magnitude, rel=1e-12)
        assert given["half_sine"] * 0.001 == pytest.approx(sine.magnitude, rel=1e-3)


def test_a_constant_push_on_the_two_lip_model_changes_its_velocity_by_dv():
    """The two-LIP model's records: the applied force integrates to dv times the mass."""
    from pushsim.sim.plants.lip import DT, run_lip

    sc = _scenario({"step": 4, "at": 0.45, "dv": 0.2, "profile": "constant"}, duration=6.0)
    trace = run_lip(sc, shadows=False).trace
    assert trace.force[:, 0].sum() * DT == pytest.approx(0.2 * MASS, rel=1e-12)


def test_a_heading_push_turns_with_the_gaits_nominal_footsteps():
    """frame = "heading": the direction turned by the yaw of the push step's stance foot
    in the planner's nominal footsteps (its landing heuristic, chained from step 0)."""
    from pushsim.planner.support import Foot
    from pushsim.sim.config.gait import timing_of

    turn = load_scenario("walk_turn")  # 0.3 rad/s, 20 steps
    timing = timing_of(turn)
    for k in (0, 1, 8, 19, 20, 25):
        push = turn.replace(duration=40.0, push=[
            {"step": k, "at": 0.5, "impulse": 5.0, "direction": [1, 0, 0],
             "frame": "heading"}]).push[0]
        stance = Foot(0.0, 0.0, 0.0)  # the stance foot of step k landed in step k - 1
        for j in range(min(k, turn.gait.steps)):
            stance = timing.landing(j, stance)
        yaw = turn.gait.heading_at(push.t)
        assert yaw == pytest.approx(stance.yaw, abs=1e-12), k
        assert push.direction == pytest.approx((math.cos(yaw), math.sin(yaw), 0.0))
        assert push.frame == "world"
    assert load_scenario("walk_forward").gait.heading_at(10.0) == 0.0


def test_gait_term_pushes_run_and_are_reported_as_given(tmp_path):
    """``pushsim run`` of a scenario whose push is given in gait terms: its summary keeps
    step, at and the profile beside the t and impulse they resolved to."""
    import json

    from pushsim.sim.cli import main

    path = tmp_path / "terms.toml"
    path.write_text('name = "terms"\nmodel = "lip"\nduration = 8.0\n[[push]]\nstep = 4\n'
                    'at = 0.45\ndv = 0.1\nprofile = "constant"\n', encoding="utf-8")
    assert main(["run", str(path), "--out", str(tmp_path / "run")]) == 0
    entry = json.loads((tmp_path / "run" / "summary.json").read_text())["pushes"][0]
    assert entry["step"] == 4 and entry["at"] == 0.45 and entry["profile"] == "constant"
    assert entry["t"] == pytest.approx(1.0 + 4 * 0.75 + 0.25 + 0.45 * 0.5)
    assert entry["delta_v"] == pytest.approx(0.1)


# ------------------------------------------------- the robot's clock (clock = "robot")


def test_a_robot_clock_push_needs_step_and_at():
    with pytest.raises(ScenarioError, match='clock = "robot": give step and at'):
        _scenario({"t": 2.0, "impulse": 5.0, "clock": "robot"})


def test_the_push_clock_starts_a_push_its_fraction_of_the_nominal_phase_after_it_begins():
    """:class:`PushClock` on a hand-made phase sequence: a swing that began 0.3 s early,
    a double support; no start before ``earliest``; one never reached given back as given."""
    from pushsim.planner.gait import Phase
    from pushsim.sim.plants.pushes import PushClock

    sc = parse_scenario({**BASE, "push": [
        {"step": 6, "at": 0.45, "impulse": 5.0, "clock": "robot"},
        {"step": 8, "at": 0.0, "in": "double_support", "impulse": 5.0, "clock": "robot"},
        {"step": 9, "at": 0.5, "impulse": 5.0},
        {"step": 13, "at": 0.5, "impulse": 5.0, "clock": "robot"}]}, "clock.toml")
    clock = PushClock(list(sc.push), sc.gait)
    assert [math.isinf(p.t) for p in clock.pushes] == [True, True, False, True]
    g = sc.gait
    early = g.time_in(6, 0.0) - 0.3  # the robot's step-6 swing, 0.3 s ahead of the gait's
    clock.tick(early - 0.004, Phase("ds", 6, early - 0.25, early, 1), early)
    assert math.isinf(clock.pushes[0].t)  # not its phase yet
    clock.tick(early, Phase("ss", 6, early, early + 0.5, 1), early + 0.004)
    assert clock.pushes[0].t == pytest.approx(early + 0.45 * g.single_support_time)
    assert clock.pushes[0].t == pytest.approx(sc.push[0].t - 0.3)
    ds = g.time_in(8, 0.0) + 0.1  # a double support that began late; at = 0: the next tick
    clock.tick(ds, Phase("ds", 8, ds, ds + 0.25, -1), ds + 0.004)
    assert clock.pushes[1].t == pytest.approx(ds + 0.004)
    assert clock.pushes[2] == sc.push[2]  # on the gait's clock: untouched
    assert clock.due([0, 1, 2, 3], ds + 0.004) == [0, 1]  # by start; 2 at 5.975 s, not yet
    applied = clock.applied()
    assert applied[3] == sc.push[3]  # step 13 never came: given back as given
    assert [p.t for p in applied[:2]] == [clock.pushes[0].t, clock.pushes[1].t]


def test_on_the_robots_clock_a_push_meets_the_swing_a_re_timed_gait_moved(tmp_path):
    """The two-LIP model with the timing layer (``all``) after IHMC's forward push: its
    steps run ahead of the gait's clock. A robot-clock push starts 0.1 of the nominal swing
    after the walker's own step-12 swing begins, where the gait's clock is in another
    step; the run's folder gives that start (summary.json, scenario.json), and the written
    scenario validates again with it, still started by the robot's phase."""
    import json

    import pushsim
    from pushsim.sim.experiments.protocol import TESTS, scenario_table
    from pushsim.sim.plants.lip import DT
    from pushsim.sim.plants.pushes import PushClock

    table = scenario_table(TESTS["forward"], 1.0) | {"model": "lip", "duration": 10.5}
    table["push"] = table["push"][:2]
    nominal = parse_scenario(table, "fwd.toml")
    assert all(p.clock == "robot" for p in nominal.push)
    res = pushsim.run(nominal, strategy="all", out=tmp_path / "run", log=False)
    assert not res.fell
    r = res.run_result
    late = r.pushes[1]
    swing = r.timing.phase(12, "ss")
    assert late.t == pytest.approx(swing.t0 + 0.1 * nominal.gait.single_support_time, abs=DT)
    assert nominal.push[1].t - late.t > 0.3  # the gait's clock is far behind the robot's
    assert r.timing.phase_at(nominal.push[1].t).step != 12  # there, another step
    pushed = np.flatnonzero(r.trace.force[:, 0] > 0.0)
    k = int(pushed[round(nominal.push[0].duration / DT)])  # the second push's first tick
    assert r.trace.t[k] == pytest.approx(late.t, abs=DT)
    entries = json.loads((tmp_path / "run" / "summary.json").read_text())["pushes"]
    assert [e["clock"] for e in entries] == ["robot"] * 2
    assert [e["t"] for e in entries] == [p.t for p in r.pushes]
    as_run = parse_scenario(json.loads((tmp_path / "run" / "scenario.json").read_text()),
                            "scenario.json")
    assert [p.t for p in as_run.push] == [p.t for p in r.pushes] == \
        [p.t for p in res.scenario.push]
    again = PushClock(as_run.push, as_run.gait)  # its t kept, yet it waits for the phase
    assert all(math.isinf(p.t) for p in again.pushes)


def test_two_robot_clock_pushes_in_one_phase_both_start_once():
    from pushsim.planner.gait import Phase
    from pushsim.sim.plants.pushes import PushClock

    sc = parse_scenario({**BASE, "push": [
        {"step": 6, "at": 0.2, "impulse": 5.0, "clock": "robot"},
        {"step": 6, "at": 0.6, "impulse": 5.0, "clock": "robot"}]}, "two.toml")
    clock = PushClock(list(sc.push), sc.gait)
    t0 = 5.0
    clock.tick(t0, Phase("ss", 6, t0, t0 + 0.5, 1), t0 + 0.004)
    first = [p.t for p in clock.pushes]
    clock.tick(t0 + 0.004, Phase("ss", 6, t0, t0 + 0.5, 1), t0 + 0.008)  # the next tick
    assert [p.t for p in clock.pushes] == first == pytest.approx([t0 + 0.1, t0 + 0.3])
