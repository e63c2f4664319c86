"""run.mp4: a whole-body run drawn headless with MuJoCo's renderer, from its run folder.

What a frame shows, two views side by side (each 480 x 360), both following the
pelvis (its position and heading low-passed over 0.3 s and 1 s, so the camera does
not sway with each step):

* left, from the side (the robot's right), right, from the front quarter;
* the push, a red arrow ending at the pushed body's CoM, 1 mm per N, while it acts;
* the plan in force's footsteps as flat soles on the ground: blue where the plan
  puts them, grey where the gait put them before the footstep change (the two
  coincide unless the plan moved a step);
* ground pins: the ZMP reference (blue), the modified ZMP (orange), the DCM (green);
* a caption: simulated time, and the push's impulse while in slow motion.

Timing: 30 frames per second at real speed, and at a quarter of real speed
(120 frames per simulated second) from 0.25 s before each push until 1.25 s after
it ends, the push and the recovery step. Window edges are snapped to the 1/30 s
frame grid, so the video has ``round(duration * 30) + 3 * sum(window * 30)`` frames
(overlapping windows merge). :func:`frame_times` gives each frame's simulated time,
which also places the video on run.rrd's ``sim_time`` timeline
(:func:`add_to_rrd`).

It draws from trace.npz (the configuration at 125 Hz, interpolated to each frame,
the pushes' forces, ZMP, DCM and plans) and scenario.json, so ``pushsim render``
draws any finished whole-body run. Rendering runs in a child process
(``python -m pushsim.sim.outputs.video``) so that its GL backend can be chosen
before MuJoCo is imported there: EGL, then OSMesa (``PUSHSIM_VIDEO_GL`` lists the
backends to try). Encoding is H.264 (yuv420p, no B-frames) with PyAV, which brings
its own FFmpeg. On this 2-core machine, about 90 ms per frame.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from pushsim.sim.outputs import palette
from pushsim.sim.outputs.palette import PIN, unit

FPS = 30
SLOW = 4  # slow motion: 1/SLOW of real speed
BEFORE, AFTER = 0.25, 1.25  # [s] slow-motion window about each push (before it, after it ends)
VIEW_W, VIEW_H = 480, 360
# (name, azimuth from the heading, elevation) [deg]: the side view shows the pendulum, the
# front quarter, from higher up, the footsteps on the ground
VIEWS = (("side", 90.0, -8.0), ("front quarter", 225.0, -28.0))
EXIT_NO_GL = 3


class VideoUnavailable(RuntimeError):
    """No GL backend could render here (the message says what each one answered)."""


def slow_windows(pushes, duration: float) -> list[tuple[float, float]]:
    """Slow-motion windows [s], snapped outward to the 1/FPS grid, merged, inside the run."""
    end = round(duration * FPS)
    spans = []
    for p in pushes:
        a = max(0, math.floor((p.start - BEFORE) * FPS + 1e-9))
        b = min(end, math.ceil((p.start + p.duration + AFTER) * FPS - 1e-9))
        if b > a:
            spans.append([a, b])
    spans.sort()
    merged: list[list[int]] = []
    for a, b in spans:
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    return [(a / FPS, b / FPS) for a, b in merged]


def frame_times(pushes, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Each frame's simulated time [s], and whether it is in slow motion."""
    end = round(duration * FPS)
    slow = [(round(a * FPS), round(b * FPS)) for a, b in slow_windows(pushes, duration)]
    times, flags = [], []
    k = 0
    for a, b in [*slow, (end, end)]:
        times += [i / FPS for i in range(k, a)]
        flags += [False] * (a - k)
        n = (b - a) * SLOW
        times += [(a + i / SLOW) / FPS for i in range(n)]
        flags += [True] * n
        k = b
    return np.array(times), np.array(flags, bool)


def _lowpass(t: np.ndarray, x: np.ndarray, tau: float) -> np.ndarray:
    """First-order low-pass of samples x(t), started at x[0]."""
    out = np.array(x, float)
    for i in range(1, len(t)):
        a = 1.0 - math.exp(-(t[i] - t[i - 1]) / tau)
        out[i] = out[i - 1] + a * (x[i] - out[i - 1])
    return out


def _configuration(trace, t: float) -> np.ndarray:
    """Qpos at time t, interpolated (the base quaternion renormalised)."""
    ts, q = trace.qpos_t, trace.qpos.astype(float)
    i = int(np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 1))
    if i + 1 >= len(ts):
        return q[-1].copy()
    s = float(np.clip((t - ts[i]) / (ts[i + 1] - ts[i]), 0.0, 1.0))
    out = (1.0 - s) * q[i] + s * q[i + 1]
    quat = out[3:7]
    out[3:7] = quat / np.linalg.norm(quat)
    return out


def check_renderable(run_dir: Path) -> str | None:
    """Why a run folder cannot be drawn, or None."""
    with np.load(run_dir / "trace.npz") as z:
        if "qpos" not in z.files:
            return ("its trace.npz has no configurations (qpos): a two-LIP run, or one "
                    "written before pushsim kept them; run it again on the whole-body robot")
    return None


# --- the child process: render and encode -------------------------------------------------


def _add(scene, kind, size, pos, rgba, mat=None) -> None:
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, kind, np.asarray(size, float), np.asarray(pos, float),
                        np.eye(3).ravel() if mat is None else np.asarray(mat, float).ravel(),
                        np.asarray(rgba, np.float32))
    scene.ngeom += 1


def _arrow(scene, start, end, rgba, width=0.02) -> None:
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3),
                        np.eye(3).ravel(), np.asarray(rgba, np.float32))
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, width, np.asarray(start, float),
                         np.asarray(end, float))
    scene.ngeom += 1


def _soles(scene, steps: np.ndarray, rgba, z: float) -> None:
    import mujoco

    from pushsim.planner.support import Sole

    sole = Sole()
    half = np.array([0.5 * (sole.front + sole.back), sole.half_width, 0.002])
    for x, y, yaw in steps:
        if not np.isfinite(x):
            continue
        c, s = math.cos(yaw), math.sin(yaw)
        mid = 0.5 * (sole.front - sole.back)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        _add(scene, mujoco.mjtGeom.mjGEOM_BOX, half, [x + c * mid, y + s * mid, z], rgba, rot)


def _caption(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    from PIL import Image, ImageDraw, ImageFont

    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    try:
        font = ImageFont.load_default(size=18)
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
    top = frame.shape[0] - 10 - 22 * len(lines)  # bottom left, below the robots' heads
    draw.rectangle((0, top, 12 + 11 * max(len(s) for s in lines), frame.shape[0]),
                   fill=(25, 25, 25))
    for i, line in enumerate(lines):
        draw.text((8, top + 4 + 22 * i), line, fill=(240, 240, 240), font=font)
    return np.asarray(img)


def _render(run_dir: Path, out: Path, at: float | None = None) -> int:
    """Child process: draw every frame and encode run.mp4 (progress lines on stdout).

    With ``at`` [s], only the frame nearest that time, as a PNG.
    """
    try:
        import mujoco

        from pushsim.sim.config.scenario import Scenario
        from pushsim.sim.outputs.records import SavedTrace
        from pushsim.sim.robot.model import load_model

        model = load_model()
        renderer = mujoco.Renderer(model, VIEW_H, VIEW_W)
    except Exception as exc:  # noqa: BLE001 - any GL failure means: not this backend
        print(f"{os.environ.get('MUJOCO_GL', '?')}: {type(exc).__name__}: {exc}",
              file=sys.stderr)
        return EXIT_NO_GL
    import av

    scenario = Scenario.model_validate_json((run_dir / "scenario.json").read_text())
    trace = SavedTrace(run_dir / "trace.npz")
    data = mujoco.MjData(model)
    duration = float(trace.qpos_t[-1]) if len(trace.qpos_t) else 0.0
    times, slow = frame_times(scenario.push, duration)
    if at is not None:
        k = int(np.argmin(np.abs(times - at)))
        times, slow = times[k:k + 1], slow[k:k + 1]
    bodies = [model.body(p.body).id for p in scenario.push]
    # camera: the pelvis position and heading, low-passed
    base = trace.qpos[:, :7].astype(float)
    yaw = np.unwrap([math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
                     for w, x, y, z in base[:, 3:7]])
    look = _lowpass(trace.qpos_t, base[:, :3], 0.3)
    heading = _lowpass(trace.qpos_t, yaw, 1.0)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance = 2.9
    opt = mujoco.MjvOption()
    dt = float(trace.t[1] - trace.t[0]) if len(trace.t) > 1 else 0.002
    container = None if at is not None else av.open(str(out), mode="w")
    if container is not None:
        stream = container.add_stream("libx264", rate=FPS)
        stream.width, stream.height, stream.pix_fmt = 2 * VIEW_W, VIEW_H, "yuv420p"
        stream.options = {"crf": "23", "preset": "veryfast", "bf": "0"}
    for n, (t, is_slow) in enumerate(zip(times, slow, strict=True)):
        data.qpos[:] = _configuration(trace, t)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        i = min(int(round(t / dt)), len(trace.t) - 1)
        j = int(np.searchsorted(trace.plan_t, t, side="right")) - 1
        force = trace.force[i]
        views = []
        for _, azimuth, elevation in VIEWS:
            cam.lookat[:] = [*(np.interp(t, trace.qpos_t, look[:, k]) for k in (0, 1)), 0.8]
            cam.azimuth = math.degrees(float(np.interp(t, trace.qpos_t, heading))) + azimuth
            cam.elevation = elevation
            renderer.update_scene(data, camera=cam, scene_option=opt)
            scene = renderer.scene
            for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
                scene.flags[flag] = 0  # software GL: each multiplies a frame's cost
            if j >= 0:
                _soles(scene, trace.plan_nominal[j], unit(palette.FOOTSTEP_NOMINAL, 0.9), 0.002)
                _soles(scene, trace.plan_steps[j], unit(palette.FOOTSTEP_MODIFIED, 0.9), 0.005)
            for p, rgba in ((trace.p_ref[i], unit(palette.ZMP_REFERENCE)),
                            (trace.p_mod[i], unit(palette.ZMP_MODIFIED)),
                            (trace.xi_act[i], unit(palette.DCM))):
                if np.all(np.isfinite(p)):  # a pin, so that a foot does not hide it
                    _add(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, [0.005, PIN / 2, 0],
                         [p[0], p[1], PIN / 2], rgba)
                    _add(scene, mujoco.mjtGeom.mjGEOM_SPHERE, [0.02, 0, 0], [p[0], p[1], PIN],
                         rgba)
            if np.linalg.norm(force) > 1e-6:
                for b in bodies:
                    tip = data.xipos[b]
                    _arrow(scene, tip - 1e-3 * force, tip, unit(palette.PUSH), 0.03)
            views.append(renderer.render())
        frame = np.concatenate(views, axis=1)
        lines = [f"t = {t:6.2f} s"]
        if is_slow:
            near = [p for p in scenario.push if p.start - BEFORE - 1e-9 <= t <=
                    p.start + p.duration + AFTER + 1e-9]
            lines.append(f"slow motion x{1 / SLOW:g}" + "".join(
                f", push {p.magnitude:g} N*s" for p in near[:1]))
        frame = _caption(frame, lines)
        if container is None:
            from PIL import Image

            Image.fromarray(frame).save(out)
            continue
        for packet in stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")):
            container.mux(packet)
        if n % 10 == 0 or n == len(times) - 1:
            print(json.dumps({"done": n + 1, "total": len(times)}), flush=True)
    if container is not None:
        for packet in stream.encode():
            container.mux(packet)
        container.close()
    return 0


# --- the parent: choose a backend, show progress ------------------------------------------


def render_run(run_dir: Path, progress: bool = True, still: float | None = None) -> Path:
    """Write ``run_dir/run.mp4`` (module docstring) and return its path.

    With ``still`` [s], only the frame nearest that time, as ``run_dir/frame_<t>.png``.

    Raises:
        ValueError: The folder cannot be drawn (:func:`check_renderable`).
        VideoUnavailable: No GL backend rendered here; the message says why.
    """
    run_dir = Path(run_dir)
    problem = check_renderable(run_dir)
    if problem is not None:
        raise ValueError(problem)
    out = run_dir / ("run.mp4" if still is None else f"frame_{still:.2f}.png")
    backends = os.environ.get("PUSHSIM_VIDEO_GL", "egl,osmesa").split(",")
    answers = []
    part = out.with_name(f"{out.stem}.part{out.suffix}")  # renamed when whole: an interrupted
    try:                                                  # render leaves no half video
        for backend in (b.strip() for b in backends if b.strip()):
            env = {**os.environ, "MUJOCO_GL": backend}
            if backend in ("egl", "osmesa"):
                env["PYOPENGL_PLATFORM"] = backend
            code, err = _child(run_dir, part, env, progress, still)
            if code == 0:
                part.replace(out)
                return out
            if code != EXIT_NO_GL:
                raise RuntimeError(f"rendering {out} failed (exit {code}): {err.strip()}")
            answers.append(err.strip() or backend)
    finally:
        part.unlink(missing_ok=True)
    raise VideoUnavailable(
        "no GL backend could render here (" + "; ".join(answers) + "). Headless machines "
        "need EGL (Debian: libegl1) or OSMesa (libosmesa6); the run's other results are "
        "written.")


def _child(run_dir: Path, out: Path, env: dict, progress: bool,
           still: float | None = None) -> tuple[int, str]:
    cmd = [sys.executable, "-m", "pushsim.sim.outputs.video", str(run_dir), str(out),
           *([] if still is None else [repr(still)])]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    assert proc.stdout is not None and proc.stderr is not None
    bar = None
    try:
        if progress:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeRemainingColumn,
            )

            name = out.name.replace(".part", "")
            bar = Progress(TextColumn(f"rendering {name} ({env['MUJOCO_GL']})"), BarColumn(),
                           MofNCompleteColumn(), TimeRemainingColumn(),
                           console=Console(stderr=True), transient=True)
            bar.start()
            task = bar.add_task("frames", total=None)
        for line in proc.stdout:
            if bar is not None:
                msg = json.loads(line)
                bar.update(task, completed=msg["done"], total=msg["total"])
        err = proc.stderr.read()
        return proc.wait(), err
    finally:
        if bar is not None:
            bar.stop()
        if proc.poll() is None:
            proc.kill()


def add_to_rrd(rrd: Path, mp4: Path, run_dir: Path) -> Path:
    """Add run.mp4 to run.rrd as a video asset (entity ``video``) on ``sim_time``.

    The video goes into its own recording of the same id, which ``rerun rrd merge``
    then merges into ``rrd`` (an .rrd cannot be appended to in place).
    """
    import rerun as rr

    from pushsim.sim.config.scenario import Scenario
    from pushsim.sim.outputs.rerun_log import recording

    scenario = Scenario.model_validate_json((run_dir / "scenario.json").read_text())
    with np.load(run_dir / "trace.npz") as z:
        duration = float(z["qpos_t"][-1])
    times, _ = frame_times(scenario.push, duration)
    part = rrd.with_name("video.part.rrd")
    rec = recording(scenario.name, scenario.seed)
    rec.save(str(part))
    asset = rr.AssetVideo(path=str(mp4))
    rec.log("video", asset, static=True)
    stamps = asset.read_frame_timestamps_nanos()
    n = min(len(stamps), len(times))
    rec.send_columns("video", indexes=[rr.TimeColumn("sim_time", duration=times[:n])],
                     columns=rr.VideoFrameReference.columns_nanos(stamps[:n]))
    rec.flush()
    rec.disconnect()
    merged = rrd.with_name("run.merged.rrd")
    exe = _rerun_exe()
    res = subprocess.run([exe, "rrd", "merge", str(rrd), str(part), "-o", str(merged)],
                         capture_output=True, text=True, check=False)
    part.unlink(missing_ok=True)
    if res.returncode != 0:
        merged.unlink(missing_ok=True)
        raise RuntimeError(f"rerun rrd merge failed: {res.stderr.strip()[-400:]}")
    merged.replace(rrd)
    return rrd


def _rerun_exe() -> str:
    import shutil

    return shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")


if __name__ == "__main__":
    sys.exit(_render(Path(sys.argv[1]), Path(sys.argv[2]),
                     float(sys.argv[3]) if len(sys.argv) > 3 else None))
