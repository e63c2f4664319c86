"""run.mp4 (pushsim.sim.outputs.video): the frame clock, the rendered file read back with
PyAV's decoder, the video inside run.rrd, and a clean refusal where it cannot be drawn."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import av
import numpy as np
import pytest

from pushsim.sim.cli import main
from pushsim.sim.config.scenario import Push
from pushsim.sim.outputs.video import FPS, SLOW, frame_times, slow_windows

pytestmark = pytest.mark.slow  # whole-body runs: not in the fast tier

RERUN = str(Path(sys.executable).parent / "rerun")


def test_frame_clock_real_speed_with_slow_motion_about_each_push():
    pushes = (Push(t=2.0, impulse=10.0), Push(t=2.6, impulse=10.0), Push(t=6.0, impulse=5.0))
    windows = slow_windows(pushes, 8.0)
    assert len(windows) == 2  # the first two windows overlap and merge
    (a0, b0), (a1, b1) = windows
    assert a0 <= 2.0 - 0.25 and b0 >= 2.65 + 1.25 and a1 <= 5.75 and b1 >= 7.3
    t, slow = frame_times(pushes, 8.0)
    assert np.all(np.diff(t) > 0) and t[0] == 0.0 and t[-1] < 8.0
    steps = np.diff(t)
    assert np.allclose(steps[slow[1:] & slow[:-1]], 1.0 / (FPS * SLOW))
    assert np.allclose(steps[~slow[1:] & ~slow[:-1]], 1.0 / FPS)
    extra = sum((b - a) * FPS * (SLOW - 1) for a, b in windows)
    assert len(t) == round(8.0 * FPS + extra)
    assert frame_times((), 8.0)[0].size == 240


@pytest.fixture(scope="module")
def rendered(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("video")
    scen = work / "video.toml"
    scen.write_text('name = "video"\nduration = 2.0\n[[push]]\nt = 1.0\nimpulse = 20.0\n')
    out = work / "run"
    assert main(["run", str(scen), "--out", str(out), "--video"]) == 0
    return out


def test_video_has_the_frames_its_clock_says(rendered):
    """Frames = duration x 30 + the slow-motion windows x 30 x 3, read back by the decoder."""
    with av.open(str(rendered / "run.mp4")) as c:
        stream = c.streams.video[0]
        assert stream.average_rate == FPS and (stream.width, stream.height) == (960, 360)
        frames = list(c.decode(stream))
    (a, b), = slow_windows((Push(t=1.0, impulse=20.0),), 2.0)
    assert len(frames) == round(2.0 * FPS) + round((b - a) * FPS) * (SLOW - 1)
    first = frames[0].to_ndarray(format="rgb24")
    assert first.std() > 10.0  # a picture, not a blank frame


def test_video_is_in_the_rrd_on_the_sim_timeline(rendered):
    rrd = rendered / "run.rrd"
    assert subprocess.run([RERUN, "rrd", "verify", str(rrd)], capture_output=True,
                          check=False).returncode == 0
    stats = subprocess.run([RERUN, "rrd", "stats", str(rrd)], capture_output=True, text=True,
                           check=False).stdout
    assert "/video" in stats and "/robot/pelvis" in stats  # beside the run's own log
    assert json.loads((rendered / "summary.json").read_text())["scenario"] == "video"


def test_render_redraws_a_run_folder(rendered):
    first = (rendered / "run.mp4").stat().st_size
    (rendered / "run.mp4").unlink()
    assert main(["render", str(rendered)]) == 0
    assert (rendered / "run.mp4").stat().st_size == pytest.approx(first, rel=0.01)
    assert main(["render", str(rendered), "--still", "1.02"]) == 0  # one frame, as a PNG
    with av.open(str(rendered / "frame_1.02.png")) as c:
        assert next(c.decode(video=0)).to_ndarray().shape[:2] == (360, 960)


def test_without_a_gl_backend_it_says_why_and_exits_3(rendered, tmp_path):
    env = {**os.environ, "PUSHSIM_VIDEO_GL": "osmesa"}  # not installed on these machines
    res = subprocess.run([sys.executable, "-m", "pushsim", "render", str(rendered)], env=env,
                         capture_output=True, text=True, check=False, timeout=300)
    if res.returncode == 0:
        pytest.skip("OSMesa renders on this machine")
    assert res.returncode == 3, res.stderr
    assert "no GL backend could render here" in res.stderr and "osmesa" in res.stderr


def test_a_lip_run_cannot_be_drawn(tmp_path, capsys):
    scen = tmp_path / "lip.toml"
    scen.write_text('name = "lip"\nmodel = "lip"\nduration = 2.0\n')
    assert main(["run", str(scen), "--out", str(tmp_path / "run"), "--video"]) == 2
    assert "only the whole-body robot" in capsys.readouterr().err
    assert main(["run", str(scen), "--out", str(tmp_path / "run")]) == 0
    assert main(["render", str(tmp_path / "run")]) == 2
    assert "no configurations" in capsys.readouterr().err


def test_an_interrupted_render_leaves_no_half_video_and_the_old_one_whole(tmp_path, monkeypatch):
    """The frames go to run.part.mp4, renamed when whole; interrupted, it is removed."""
    from pushsim.sim.outputs import video

    (tmp_path / "run.mp4").write_bytes(b"the video of before")

    def interrupted(run_dir, out, env, progress, still=None):
        out.write_bytes(b"half a vid")
        raise KeyboardInterrupt

    monkeypatch.setattr(video, "check_renderable", lambda run_dir: None)
    monkeypatch.setattr(video, "_child", interrupted)
    with pytest.raises(KeyboardInterrupt):
        video.render_run(tmp_path, progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mp4"]
    assert (tmp_path / "run.mp4").read_bytes() == b"the video of before"
