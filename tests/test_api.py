"""The Python API (pushsim.run, pushsim.load_scenario, scenarios built in code) and the
built-in scenarios by name."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import pushsim
from pushsim.sim.cli import main
from pushsim.sim.config.resources import builtin_scenarios
from pushsim.sim.config.scenario import Push, Scenario, ScenarioError


def test_importing_pushsim_imports_no_simulator():
    code = "import sys, pushsim; print('mujoco' in sys.modules, 'pushsim.sim.api' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "False"]


@pytest.mark.slow
def test_run_by_name_returns_the_summary_trace_and_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    sc = pushsim.load_scenario("lip_hierarchy").replace(duration=6.0, push=[
        {"t": 4.25, "impulse": 30.0}], expect={})
    result = pushsim.run(sc)
    assert result.model == "lip"  # the scenario's own model when none is given
    assert result.out == tmp_path / "runs" / "lip_hierarchy" or \
        result.out.resolve() == (tmp_path / "runs" / "lip_hierarchy").resolve()
    assert (result.out / "summary.json").is_file() and result.files["figures"]
    assert result["pushes"][0]["response"] == "zmp" and not result.fell and result.held
    assert set(result) == set(result.summary) and len(result) == len(result.summary)
    assert result.trace.p_ref.shape == (len(result.trace.t), 2) and result.wholebody is None
    assert "lip_hierarchy (lip, full): no fall" in repr(result)


def test_a_scenario_built_in_code_is_validated_like_a_file():
    with pytest.raises(ScenarioError) as exc:
        Scenario(name="x", duration=-1.0)
    assert exc.value.messages == ["Scenario(...): duration: must be >= 0.002 (got -1.0)"]
    with pytest.raises(ScenarioError, match=r"Push\(\.\.\.\): impulse: must be > 0"):
        Push(t=1.0, impulse=-3.0)
    sc = Scenario(name="code", duration=4.0, model="lip")
    with pytest.raises(ScenarioError, match=r"code \(with_push\): push\[0\]\.impulse"):
        sc.with_push(t=1.0, impulse=0.0)
    with pytest.raises(ScenarioError, match="push must end within the run"):
        sc.with_push(t=3.99, impulse=5.0)
    two = sc.with_push(t=1.0, impulse=5.0).with_push(t=2.0, peak_force=600.0, impulse=10.0)
    assert [p.magnitude for p in two.push] == pytest.approx([5.0, 10.0])
    assert sc.push == ()  # frozen: with_push made copies


def test_with_push_keeps_the_expectations_whole():
    fig7 = pushsim.load_scenario("paper_fig7")
    with pytest.raises(ScenarioError, match=r"expect\.responses"):
        fig7.with_push(t=30.0, impulse=5.0)  # the new push needs its expected response
    more = fig7.with_push(t=30.0, impulse=5.0, response="none")
    assert more.expect.responses[-1] == "none" and len(more.push) == len(fig7.push) + 1


def test_a_push_on_a_body_the_robot_lacks_is_refused_before_running(tmp_path):
    sc = Scenario(name="code", duration=2.0, push=(Push(t=1.0, impulse=5.0, body="tail"),))
    with pytest.raises(ScenarioError, match=r"push\[0\]\.body: unknown body 'tail'"):
        pushsim.run(sc, out=tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_bad_model_strategy_or_planner_are_refused(tmp_path):
    for kwargs, field in (({"model": "spring"}, "model"), ({"strategy": "luck"}, "strategy"),
                          ({"planner": "later"}, "planner")):
        with pytest.raises(ValueError, match=f"{field}: one of"):
            pushsim.run("stand", out=tmp_path / "x", **kwargs)
    assert not (tmp_path / "x").exists()


def test_unknown_names_list_the_built_ins(capsys):
    with pytest.raises(ScenarioError, match="no such file, nor a built-in scenario"):
        pushsim.load_scenario("paper_fig8")
    assert main(["run", "paper_fig8"]) == 2
    err = capsys.readouterr().err
    assert "paper_fig7" in err and "pushsim scenarios" in err


def test_builtin_names_are_the_scenarios_own(capsys):
    for name, path in builtin_scenarios().items():
        assert pushsim.load_scenario(name).name == name == path.stem
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in builtin_scenarios():
        assert name in out
    assert "Stand in the home pose" in out  # descriptions are shown


@pytest.mark.slow
def test_a_script_without_the_main_guard_stops_with_a_clear_error(tmp_path):
    """The planner process starts with spawn, which re-imports the calling script: without
    `if __name__ == "__main__":` the run must say so and stop, not hang."""
    script = tmp_path / "unguarded.py"
    script.write_text(textwrap.dedent(f"""
        import pushsim
        sc = pushsim.Scenario(name="g", duration=0.2)
        pushsim.run(sc, log=False, out={str(tmp_path / "out")!r})
    """))
    res = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=120, check=False)
    assert res.returncode != 0
    assert 'if __name__ == "__main__":' in res.stderr
    assert "PlannerStartError" in res.stderr
    guarded = tmp_path / "guarded.py"
    guarded.write_text(textwrap.dedent(f"""
        import pushsim
        if __name__ == "__main__":
            r = pushsim.run(pushsim.Scenario(name="g", duration=0.2), log=False,
                            out={str(tmp_path / "out")!r})
            print(r.fell)
    """))
    res = subprocess.run([sys.executable, str(guarded)], capture_output=True, text=True,
                         timeout=120, check=False)
    assert res.returncode == 0 and res.stdout.split()[-1] == "False", res.stderr[-2000:]


def test_whole_body_result_carries_the_robots_records(tmp_path):
    r = pushsim.run(pushsim.Scenario(name="wb", duration=0.5), log=False, out=tmp_path)
    assert r.model == "mujoco" and r.wholebody is not None
    t, q = r.wholebody.qpos
    assert q.shape == (len(t), 7 + 33) and np.all(np.diff(t) > 0)  # free joint + hinges
    assert r["planner"]["mode"] == "lockstep"
