"""A run folder is owned while written, and an interrupted run says so: a real SIGINT (to
the whole process group, as Ctrl-C sends it) and SIGTERM of ``pushsim run``, two runs
into one folder, and a rerun into a finished folder (pushsim.sim.outputs.folder)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pushsim.sim.cli import main
from pushsim.sim.outputs.folder import MARKER

PUSHSIM = str(Path(sys.executable).parent / "pushsim")


def _start(out: Path) -> subprocess.Popen:
    """``pushsim run paper_fig7`` (36 s simulated) in its own process group, once it runs."""
    p = subprocess.Popen([PUSHSIM, "run", "paper_fig7", "--no-log", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    deadline = time.monotonic() + 60.0
    while not (out / MARKER).is_file() and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(4.0)  # into the run proper: the planner process started, ticks going
    assert p.poll() is None
    return p


@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_run_says_where_it_stopped_and_leaves_its_folder_marked(
        tmp_path, capsys, sig, code):
    out = tmp_path / "run"
    p = _start(out)
    os.killpg(p.pid, sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == code
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("interrupted at t = ") and "of 36 s" in last and MARKER in last
    assert sorted(x.name for x in out.iterdir()) == [MARKER]  # nothing that looks finished
    assert main(["report", str(out)]) == 2
    assert "an incomplete run" in capsys.readouterr().err
    # run again (on the two-LIP model: seconds; its [expect] is the robot's), it is replaced
    assert main(["run", "paper_fig7", "--model", "lip", "--out", str(out)]) in (0, 1)
    assert not (out / MARKER).exists() and (out / "summary.json").is_file()


@pytest.mark.slow
def test_a_second_run_into_a_folder_being_written_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    p = _start(out)
    try:
        assert main(["run", "stand", "--model", "lip", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "another run is writing it" in err and f"pid {p.pid}" in err
        assert sorted(x.name for x in out.iterdir()) == [MARKER]
    finally:
        os.killpg(p.pid, signal.SIGTERM)
        p.communicate(timeout=60)


def test_a_rerun_replaces_the_folder_whole(tmp_path, capsys):
    pushed = tmp_path / "pushed.toml"
    pushed.write_text('name = "a"\nmodel = "lip"\nduration = 3.0\n'
                      '[[push]]\nt = 1.5\nimpulse = 5.0\n', encoding="utf-8")
    calm = tmp_path / "calm.toml"
    calm.write_text('name = "b"\nmodel = "lip"\nduration = 2.0\n', encoding="utf-8")
    out = tmp_path / "run"
    (out).mkdir()
    (out / "mine.txt").write_text("not a run's")  # not an output: left alone
    assert main(["run", str(pushed), "--out", str(out)]) == 0
    assert (out / "figures" / "push_0.png").is_file()
    assert main(["run", str(calm), "--out", str(out)]) == 0
    capsys.readouterr()
    assert not (out / "figures" / "push_0.png").exists()  # the first run's, gone
    assert (out / "mine.txt").read_text() == "not a run's" and not (out / MARKER).exists()


@pytest.mark.slow
def test_an_interrupted_ablation_stops_its_workers_and_keeps_nothing(tmp_path):
    """Ctrl-C (SIGINT to the group) while two workers run: they are stopped, not awaited."""
    from pushsim.sim.outputs.folder import ABLATION_MARKER

    out = tmp_path / "ablation"
    p = subprocess.Popen([PUSHSIM, "ablate", "ablation_forward", "--jobs", "2", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    deadline = time.monotonic() + 60.0
    while not (out / ABLATION_MARKER).is_file() and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(3.0)  # the workers started, their first whole-body runs going
    assert p.poll() is None
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=30)  # the 18 runs would take minutes
    assert p.returncode == 130 and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("interrupted after ")
    assert "nothing kept" in err and sorted(x.name for x in out.iterdir()) == [ABLATION_MARKER]
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:  # the workers and their planner processes end too
        try:
            os.killpg(p.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("a process of the ablation is still running")
