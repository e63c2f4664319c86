"""The ``pushsim`` command line: model-info, the run skeleton, the README's commands."""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from pushsim.sim.cli import main
from pushsim.sim.outputs.records import SavedTrace

REPO_ROOT = Path(__file__).resolve().parents[1]  # the checkout (README.md, .ci/run)


def test_model_info_table(capsys):
    assert main(["model-info"]) == 0
    out = capsys.readouterr().out
    assert "33 (+ 6 floating base)" in out
    mass = float(re.search(r"total mass\s*│\s*([\d.]+) kg", out).group(1))
    height = float(re.search(r"standing height\s*│\s*([\d.]+) m", out).group(1))
    assert mass == pytest.approx(85.0, rel=0.01) and height == pytest.approx(1.68, abs=0.02)
    for name in ("left_knee", "right_gripper", "imu_quat", "left_foot_torque"):
        assert name in out


def test_model_info_json(capsys):
    assert main(["model-info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["actuated_dof"] == 33 and len(info["joints"]) == 33
    assert info["joints"] == info["actuators"]


def test_run_bad_scenario_is_exit_2_and_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nduration = -1.0\n')
    out = tmp_path / "out"
    assert main(["run", str(bad), "--out", str(out)]) == 2
    assert "duration" in capsys.readouterr().err
    assert not out.exists()


def test_run_into_a_folder_that_cannot_be_made_is_exit_2_before_the_run(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["run", "stand", "--model", "lip", "--out", str(blocker / "run")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "cannot make the run's folder" in err


def test_readme_test_command_is_what_ci_runs():
    """.ci/run runs exactly the README's test command."""
    readme = (REPO_ROOT / "README.md").read_text()
    ci = (REPO_ROOT / ".ci" / "run").read_text()
    command = re.search(r"^TEST_COMMAND='(.+)'$", ci, re.M).group(1)
    assert command in readme


def test_console_script_installed():
    script = Path(sys.executable).parent / "pushsim"
    res = subprocess.run([str(script), "--help"], check=False, capture_output=True, text=True)
    assert res.returncode == 0 and "model-info" in res.stdout


@pytest.mark.slow
def test_report_redraws_a_runs_figures(tmp_path, capsys):
    """`pushsim report RUN_DIR` rebuilds the Fig. 7-9 figures from the run's saved trace."""
    scen = tmp_path / "short.toml"
    scen.write_text('name = "short"\nmodel = "lip"\nduration = 4.0\n'
                    '[[push]]\nt = 2.0\nimpulse = 30.0\n')
    run = tmp_path / "run"
    assert main(["run", str(scen), "--out", str(run)]) == 0
    first = (run / "figures" / "push_0.png").read_bytes()
    for png in (run / "figures").glob("*.png"):
        png.unlink()
    assert main(["report", str(run)]) == 0
    assert (run / "figures" / "push_0.png").read_bytes() == first  # same data, same picture
    shadow_t, shadow_ref = SavedTrace(run / "trace.npz").shadows[0]  # the dashed unpushed ZMP
    assert shadow_t[0] == pytest.approx(2.0) and shadow_ref.shape == (len(shadow_t), 2)
    assert (run / "figures" / "timeseries.png").stat().st_size > 10_000
    assert main(["report", str(tmp_path / "nothing")]) == 2
    assert "missing" in capsys.readouterr().err


def test_capability_direction_names_and_bad_direction(capsys):
    from pushsim.sim.cli.common import parse_direction as _direction

    assert _direction("backward") == (-1.0, 0.0, 0.0) and _direction("0,3,4") == (0.0, 0.6, 0.8)
    assert main(["capability", "--direction", "up-ish"]) == 2
    assert "forward, backward, left, right (got 'up-ish')" in capsys.readouterr().err


def test_view_without_a_display_points_to_the_web_viewer(tmp_path, capsys, monkeypatch):
    (tmp_path / "run.rrd").write_bytes(b"")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", str(tmp_path)]) == 3
    assert "--web" in capsys.readouterr().err


def test_view_web_refuses_a_taken_port_and_a_missing_log(tmp_path, capsys):
    """`pushsim view --web` checks its ports before it starts anything (exit 2)."""
    assert main(["view", str(tmp_path), "--web"]) == 2
    assert "run.rrd: no such file" in capsys.readouterr().err
    (tmp_path / "run.rrd").write_bytes(b"")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["view", str(tmp_path), "--web", "--port", str(port)]) == 2
    assert f"port {port} on 127.0.0.1 is taken (--port)" in capsys.readouterr().err
    assert main(["view", str(tmp_path), "--web", "--bind", "no.such.host.invalid"]) == 2
    assert "--bind no.such.host.invalid: not an address" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["view", str(tmp_path), "--web", "--port", "70000"])


def test_a_realtime_run_says_whether_the_machine_held_real_time():
    """``pushsim run --planner realtime`` prints its late ticks, and warns when more than
    0.1 % were late (this 2-core machine on 2026-12-24: 8499 of 8500, the tick's median
    1.42 ms of its 2 ms period); lockstep and in-process runs print nothing of it."""
    from pushsim.sim.cli.run import realtime_lines

    late = {"ticks": 8500, "late_ticks": 8499, "late_share": 0.999882, "worst_ms": 2446.202,
            "tolerance_ms": 2.0, "loop_realtime_factor": 0.8779}
    summary = {"control_tick_ms": {"median": 1.4167, "late": late},
               "planner": {"latency_ms": {"median": 5.48, "p99": 10.9}}}
    lines = realtime_lines(summary)
    assert "8499 of 8500 control ticks started late (99.99 %" in lines[0]
    assert "worst 2446.2 ms" in lines[0] and "held 0.878 of real time" in lines[0]
    assert "p99 10.9 ms" in lines[0]
    assert len(lines) == 2 and "did not hold real time" in lines[1] and "1.4167 ms" in lines[1]
    held = {**late, "late_ticks": 1, "late_share": 0.000118, "worst_ms": 12.0}
    assert len(realtime_lines({**summary, "control_tick_ms": {"median": 0.7, "late": held}})) == 1
    assert realtime_lines({"control_tick_ms": {"median": 0.7, "late": None},
                           "planner": {}}) == []
    assert realtime_lines({"planner": {}}) == []  # the two-LIP model: no control tick


def test_the_run_table_fits_80_columns_and_an_ablation_says_its_expectations_went_unchecked(
        tmp_path, capsys, monkeypatch):
    """Piped (rich's 80 columns), the push table's cells are whole; a strategy other than
    the paper's does not claim its [expect] held."""
    monkeypatch.setenv("COLUMNS", "80")
    scen = tmp_path / "three.toml"
    scen.write_text('name = "three"\nmodel = "lip"\nduration = 5.0\n'
                    '[[push]]\nt = 2.0\nimpulse = 3.0\n[[push]]\nt = 3.0\nimpulse = 12.5\n'
                    'direction = [0.7, 0.7, 0.0]\n[[push]]\nt = 4.0\nimpulse = 30.0\n'
                    '[expect]\nfall = true\n', encoding="utf-8")
    assert main(["run", str(scen), "--out", str(tmp_path / "a")]) == 1  # it did not fall
    out = capsys.readouterr().out
    table = [line for line in out.splitlines() if line[:1] in "┏┃┡│└"]
    assert len(table) >= 6 and max(len(line) for line in table) <= 80
    assert "…" not in out and "zmp" in out and "expectation failed" in out
    assert main(["run", str(scen), "--out", str(tmp_path / "b"), "--strategy", "zmp"]) == 0
    out = capsys.readouterr().out
    assert "expectations: not checked (strategy zmp" in out and "held" not in out


def test_an_unexpected_error_is_one_line_naming_the_saved_traceback(monkeypatch, capsys):
    """Anything but refused input is a bug: exit 70, one line, the traceback in a file."""
    from pushsim.sim.cli import params

    def broken(args):
        raise ZeroDivisionError("a planted bug")

    monkeypatch.delenv("PUSHSIM_TRACEBACK", raising=False)
    monkeypatch.setattr(params, "cmd_params", broken)
    assert main(["params"]) == 70
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "a bug in pushsim (ZeroDivisionError: a planted bug)" in lines[0]
    saved = Path(re.search(r"report it with (\S+), which", lines[0]).group(1))
    text = saved.read_text(encoding="utf-8")
    saved.unlink()
    assert "command: pushsim params" in text and "Traceback" in text and "in broken" in text
    monkeypatch.setenv("PUSHSIM_TRACEBACK", "1")  # a developer's: raised as it is
    with pytest.raises(ZeroDivisionError):
        main(["params"])


def test_a_reader_that_leaves_early_is_not_an_error():
    """``pushsim scenarios | head -1``: no BrokenPipeError traceback, exit 141."""
    pushsim = str(Path(sys.executable).parent / "pushsim")
    proc = subprocess.Popen([pushsim, "params"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # gone before the first line
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) in (0, 141) and "Traceback" not in err, err
