"""Scenario files: every shipped one is accepted, every malformed one refused."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from pushsim.planner.gait import LEFT, RIGHT
from pushsim.sim.cli import main
from pushsim.sim.config.gait import timing_of
from pushsim.sim.config.resources import SCENARIO_DIR
from pushsim.sim.config.scenario import ScenarioError, load_scenario

SCENARIOS = sorted((SCENARIO_DIR).glob("*.toml"))
HEAD = 'name = "bad"\nduration = 36.0\n'
PUSH = '[[push]]\nt = 12.0\nimpulse = 16.5\n'

# (id, file text, field named in the message, words of the problem)
BAD = [
    ("toml_syntax", 'name = "bad"\nduration = \n', "TOML syntax error", "line 2"),
    ("unknown_top_key", HEAD + "durration = 3.0\n", "durration", "unknown key"),
    ("unknown_nested_key", HEAD + "[gait]\nstep_tme = 0.7\n", "gait.step_tme", "unknown key"),
    ("missing_name", "duration = 3.0\n", "name", "required"),
    ("bad_name", 'name = "Bad Name"\nduration = 3.0\n', "name", "must match"),
    ("type_duration", 'name = "bad"\nduration = "ten"\n', "duration", "valid number"),
    ("type_bool", HEAD + '[planner]\nfootstep_optimization = "yes"\n',
     "planner.footstep_optimization", "valid boolean"),
    ("type_side", HEAD + "[gait]\nfirst_swing = 3\n", "gait.first_swing", "'left' or 'right'"),
    ("zero_duration", 'name = "bad"\nduration = 0.0\n', "duration", "must be >= 0.002"),
    ("tiny_duration", 'name = "bad"\nduration = 1e-9\n', "duration", "must be >= 0.002"),
    ("negative_step_time", HEAD + "[gait]\nstep_time = -0.5\n", "gait.step_time",
     "must be >= 0.3"),
    ("zero_ds", HEAD + "[gait]\ndouble_support_time = 0.0\n", "gait.double_support_time",
     "must be >= 0.002"),
    ("ds_over_half", HEAD + "[gait]\nstep_time = 0.5\ndouble_support_time = 0.3\n",
     "gait.double_support_time", "at most half of step_time"),
    # a probe's table: each passed `pushsim check` and then broke `pushsim run`
    ("duration_inf", 'name = "bad"\nduration = inf\n', "duration", "must be finite"),
    ("duration_huge", 'name = "bad"\nduration = 1e12\n', "duration", "must be <= 3600"),
    ("tiny_steps", HEAD + "[gait]\nstep_time = 1e-6\ndouble_support_time = 1e-7\n",
     "gait.step_time", "must be >= 0.3"),
    ("too_many_pushes", HEAD + "[[push]]\nt = 1.0\nimpulse = 1.0\n" * 3000, "push",
     "at most 100 pushes"),
    # and the other bounds (sim/config/bounds.py)
    ("long_steps", HEAD + "[gait]\nstep_time = 2.5\n", "gait.step_time", "must be <= 2"),
    ("step_off_tick", HEAD + "[gait]\nstep_time = 0.7513\n", "gait.step_time",
     "whole number of control ticks"),
    ("ds_off_tick", HEAD + "[gait]\ndouble_support_time = 0.2501\n",
     "gait.double_support_time", "whole number of control ticks"),
    ("too_fast", HEAD + "[gait]\ncommands = [{ t = 0.0, vx = 0.6 }]\n", "gait.commands[0]",
     "the step region allows 0.370 m"),
    ("too_wide", HEAD + "[gait]\ncommands = [{ t = 0.0, vy = 0.3 }]\n", "gait.commands[0]",
     "the step region allows"),
    ("too_much_turn", HEAD + "[gait]\ncommands = [{ t = 0.0, yaw_rate = 1.0 }]\n",
     "gait.commands[0].yaw_rate", "at most 0.7 rad"),
    ("command_nan", HEAD + "[gait]\ncommands = [{ t = 0.0, vx = nan }]\n",
     "gait.commands[0].vx", "must be finite"),
    ("push_t_inf", HEAD + "[[push]]\nt = inf\nimpulse = 5.0\n", "push[0].t", "must be finite"),
    ("huge_impulse", HEAD + "[[push]]\nt = 12.0\nimpulse = 1e4\n", "push[0].impulse",
     "must be <= 600"),
    ("huge_force", HEAD + "[[push]]\nt = 12.0\npeak_force = 1e6\nduration = 0.05\n",
     "push[0].peak_force", "must be <= 20000"),
    ("push_too_short", HEAD + PUSH + "duration = 0.0005\n", "push[0].duration",
     "must be >= 0.001"),
    ("push_peak_too_high", HEAD + "[[push]]\nt = 12.0\nimpulse = 500.0\nduration = 0.01\n",
     "push[0].duration", "peaks at 78540 N"),
    ("negative_impulse", HEAD + "[[push]]\nt = 12.0\nimpulse = -3.0\n", "push[0].impulse",
     "must be > 0"),
    ("zero_push_duration", HEAD + PUSH + "duration = 0.0\n", "push[0].duration",
     "must be >= 0.001"),
    ("zero_direction", HEAD + PUSH + "direction = [0.0, 0.0, 0.0]\n", "push[0].direction",
     "non-zero"),
    ("short_direction", HEAD + PUSH + "direction = [1.0, 0.0]\n", "push[0].direction",
     "3 components"),
    ("unknown_body", HEAD + PUSH + 'body = "tail"\n', "push[0].body", "unknown body 'tail'"),
    ("push_after_run", HEAD + "[[push]]\nt = 40.0\nimpulse = 5.0\n", "push[0].t",
     "within the run"),
    ("push_overlaps_end", HEAD + "[[push]]\nt = 35.99\nimpulse = 5.0\n", "push[0].t",
     "within the run"),
    ("no_magnitude", HEAD + "[[push]]\nt = 12.0\n", "push[0]",
     "give impulse [N*s], dv [m/s] or peak_force [N]"),
    ("all_three", HEAD + PUSH + "peak_force = 500.0\nduration = 0.05\n", "push[0]",
     "not all three"),
    ("commands_order", HEAD + "[gait]\ncommands = [{ t = 2.0, vx = 0.1 }, { t = 1.0 }]\n",
     "gait.commands[1].t", "increasing time order"),
    ("steps_after_run", HEAD + "[gait]\nsteps = 60\n", "gait.steps", "after the run"),
    ("responses_count", HEAD + PUSH + '[expect]\nresponses = ["zmp", "none"]\n',
     "expect.responses", "one entry per push"),
    ("unknown_response", HEAD + PUSH + '[expect]\nresponses = ["maybe"]\n',
     "expect.responses[0]", "'none', 'zmp' or 'footstep'"),
    ("ablation_count", HEAD + PUSH + '[expect.ablation]\nzmp = ["fell", "fell"]\n',
     "expect.ablation.zmp", "one entry per push"),
    ("ablation_outcome", HEAD + PUSH + '[expect.ablation]\nfull = ["maybe"]\n',
     "expect.ablation.full[0]", "'survived' or 'fell'"),
    ("ablation_strategy", HEAD + PUSH + '[expect.ablation]\nankle = ["fell"]\n',
     "expect.ablation.ankle", "unknown key"),
]


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenarios_are_valid(path):
    scenario = load_scenario(path)
    assert scenario.name == path.stem


def test_walk_in_place_is_the_papers_gait():
    s = load_scenario(SCENARIO_DIR / "walk_in_place.toml")
    assert (s.gait.steps, s.gait.step_time, s.gait.double_support_time) == (44, 0.75, 0.25)
    assert s.gait.step_start(44) <= s.duration
    assert not s.push and s.expect.fall is False


@pytest.mark.parametrize(("case", "text", "field", "problem"), BAD, ids=[b[0] for b in BAD])
def test_bad_input_refused(tmp_path, capsys, case, text, field, problem):
    path = tmp_path / f"{case}.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    line = next((m for m in err.value.messages if field in m), None)
    assert line is not None, err.value.messages
    assert line.startswith(f"{path}: ") and problem in line, line
    out = tmp_path / "out"
    assert main(["check", str(path)]) == 2
    assert main(["run", str(path), "--out", str(out)]) == 2
    stderr = capsys.readouterr().err
    assert field in stderr and problem in stderr and "Traceback" not in stderr
    assert not out.exists()  # nothing written


def test_check_reports_every_bad_file(tmp_path, capsys):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text('name = "a"\nduration = -1.0\n')
    b.write_text('name = "b"\nduration = 1.0\nfoo = 1\n')
    assert main(["check", str(a), str(SCENARIOS[0]), str(b)]) == 2
    cap = capsys.readouterr()
    assert f"{a}: duration" in cap.err and f"{b}: foo" in cap.err and "ok" in cap.out


def test_missing_file(tmp_path, capsys):
    assert main(["check", str(tmp_path / "nope.toml")]) == 2
    assert "cannot read file" in capsys.readouterr().err


def test_cli_bad_input_has_no_traceback(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(HEAD + "[[push]]\nt = 12.0\nimpulse = -1.0\n")
    res = subprocess.run([sys.executable, "-m", "pushsim", "check", str(path)],
                         check=False, capture_output=True, text=True, cwd=SCENARIO_DIR)
    assert res.returncode == 2
    assert "push[0].impulse" in res.stderr and "Traceback" not in res.stderr


def test_config_is_immutable():
    s = load_scenario(SCENARIOS[0])
    with pytest.raises(Exception):  # pydantic's frozen-instance error
        s.duration = 1.0  # type: ignore[misc]


def test_push_profile_integrates_to_impulse(tmp_path):
    """Half-sine force: numerical integral equals the stated impulse; peak_force converts."""
    path = tmp_path / "p.toml"
    path.write_text(HEAD + "[[push]]\nt = 2.0\nimpulse = 16.5\nduration = 0.03\n"
                    "direction = [3.0, 4.0, 0.0]\n[[push]]\nt = 5.0\npeak_force = 600.0\n")
    s = load_scenario(path)
    p = s.push[0]
    assert p.direction == pytest.approx((0.6, 0.8, 0.0))
    t = np.linspace(p.t - 0.01, p.t + p.duration + 0.01, 200001)
    f = np.array([p.force(ti) for ti in t])
    integral = np.trapezoid(f, t, axis=0)
    np.testing.assert_allclose(np.linalg.norm(integral), 16.5, rtol=1e-6)
    q = s.push[1]
    assert q.magnitude == pytest.approx(2 * 600.0 * 0.05 / math.pi)
    assert q.peak == pytest.approx(600.0)


def test_impulse_and_peak_give_a_rigid_bar_push(tmp_path):
    """Impulse and peak force together: the half sine lasts as long as they need."""
    path = tmp_path / "p.toml"
    path.write_text(HEAD + "[[push]]\nt = 2.0\nimpulse = 16.5\npeak_force = 600.0\n")
    p = load_scenario(path).push[0]
    assert p.duration == pytest.approx(16.5 * math.pi / 1200.0)  # 43.2 ms
    assert p.magnitude == 16.5 and p.peak == pytest.approx(600.0)
    t = np.linspace(p.t, p.t + p.duration, 100001)
    f = np.array([p.force(ti)[0] for ti in t])
    assert np.trapezoid(f, t) == pytest.approx(16.5, rel=1e-6)
    assert f.max() == pytest.approx(600.0, rel=1e-6)


def test_gait_clock():
    s = load_scenario(SCENARIO_DIR / "walk_in_place.toml")
    g = s.gait
    assert g.step_start(0) == 1.0 and g.step_start(1) == 1.75
    assert g.step_start(2) + g.double_support_time == pytest.approx(1.25 + 0.75 * 2)
    clock = timing_of(s)  # the planner's gait clock, built from [gait]
    assert [clock.swing(k) for k in range(3)] == [LEFT, RIGHT, LEFT]
    assert clock.command_at(0.5).vx == 0.0


def test_the_bounds_hold_for_scenarios_built_in_code():
    """The same bounds refuse a scenario built in code (sim/config/bounds.py), naming the field."""
    from pushsim.sim.config.scenario import Gait, Push

    with pytest.raises(ScenarioError, match=r"impulse: must be <= 600"):
        Push(t=1.0, impulse=1e4)
    with pytest.raises(ScenarioError, match=r"step_time: must be >= 0.3"):
        Gait(step_time=1e-6, double_support_time=1e-7)
    s = load_scenario(SCENARIO_DIR / "walk_in_place.toml")
    with pytest.raises(ScenarioError, match=r"duration: must be finite"):
        s.replace(duration=math.inf)
    with pytest.raises(ScenarioError, match=r"at most 100 pushes"):
        s.replace(push=[{"t": 2.0 + 0.01 * i, "impulse": 1.0} for i in range(101)])


def test_a_scenario_validated_again_keeps_its_push_directions_bit_for_bit():
    """pushsim.run of a Scenario re-validates it (check_scenario): a push direction that the
    loader normalised is unit to rounding and must come through unchanged, or the same
    scenario would run differently from a path and from a Scenario."""
    from pathlib import Path

    from pushsim.sim.config.scenario import check_scenario

    sc = load_scenario(Path(__file__).parent / "data" / "regression.toml")
    again = check_scenario(check_scenario(sc))
    assert [p.direction for p in again.push] == [p.direction for p in sc.push]
    assert sc.push[1].direction != (1.0, 0.3, 0.0)  # it was normalised, once
    assert sc.replace(duration=6.5).push[1].direction == sc.push[1].direction
