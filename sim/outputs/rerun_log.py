"""run.rrd: the run in the Rerun viewer, written headless after the run from its records.

Logged after the run rather than during it, so that logging costs the control
loop nothing but storing its configuration at 125 Hz (body poses at 31.25 Hz are
their forward kinematics). Entities (timeline ``sim_time``):

* ``robot/<body>``: per-body transforms; ``robot/<body>/<geom>``: the visual geoms
  as primitives (MuJoCo has no Rerun importer);
* ``world/push``: the push force as an arrow at the body it acts on (1 mm per N);
* ``world/zmp/{reference,modified,measured}``, ``world/dcm``, ``world/com``: pins
  standing on their ground projections (a ball PIN high on a stem, so that a foot does
  not hide it); ``world/support``: the support polygon; ``world/footsteps/modified``
  and ``.../nominal``: the plan in force's footsteps as sole outlines, after and
  before its footstep change;
* ``plots/...``: the paper's Fig. 7 series — force, inclination error, virtual ZMP,
  ZMP x and y (reference, modified, measured, and each push's unpushed shadow),
  footstep change, foot x — and the QP's solve time and status (0 solved, 1 relaxed,
  2 failed).

Every quantity has its colour from :mod:`pushsim.sim.outputs.palette`, as in the
figures and the video. A default blueprint opens on the 3-D view, its camera following
the pelvis, beside the plots in three tabs (TABS); each plot's y range keeps its
legend's height free above the data. The video (entity ``video``, added by
:func:`pushsim.sim.outputs.video.add_to_rrd`) is in a tab behind the 3-D view.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pushsim.planner.support import Foot, Sole, corners, polygon
from pushsim.sim.outputs import palette
from pushsim.sim.outputs.palette import PIN
from pushsim.sim.outputs.records import plan_footsteps
from pushsim.sim.plants.spool import release
from pushsim.sim.robot.conventions import wxyz_to_xyzw

STATUS_CODE = {"solved": 0, "full_sole": 0.5, "relaxed": 1, "failed": 2}  # 0.5: strict, full soles
# The plots (the paper's Fig. 7 and more), in tabs of a few, so that each plot is tall
# enough to keep its legend clear of its data
TABS = (("push", ("force", "inclination_error", "virtual_zmp")),
        ("ZMP", ("zmp_x", "zmp_y")),
        ("steps, QP", ("footstep_change", "foot_x", "qp")))
TITLES = {"force": "push force [N]", "inclination_error": "inclination error Δx [m]",
          "virtual_zmp": "virtual ZMP [m]", "zmp_x": "ZMP x [m]", "zmp_y": "ZMP y [m]",
          "footstep_change": "footstep change [m]", "foot_x": "foot x [m]", "qp": "QP",
          "trunk": "trunk turn [rad]"}
# The legend's height [px] per entry and its margin, and a plot's height [px] in a tab of
# n plots at the viewer's default size (1000 px high): what to keep free above the data
LEGEND_ROW, LEGEND_PAD, TAB_HEIGHT, PLOT_CHROME = 23.0, 20.0, 840.0, 50.0
MARKER_RADIUS, STEM_RADIUS = 0.03, 0.005  # [m]
POSE_STRIDE = 4  # recorded configurations (125 Hz) per logged body pose: 31.25 Hz
POSE_CHUNK = 1000  # body poses computed and sent at a time (memory on long runs)
SERIES_CHUNK = 10000  # a plot series' samples sent at a time (20 s at 500 Hz)
FLOOR_MARGIN = 1.5  # [m] of floor around the footholds


def _geoms(rec: rr.RecordingStream, model: mujoco.MjModel) -> None:
    """Static visual geoms under their bodies."""
    for g in range(model.ngeom):
        if model.geom_group[g] != 2 or model.geom_bodyid[g] == 0:
            continue
        body = model.body(model.geom_bodyid[g]).name
        path = f"robot/{body}/{model.geom(g).name or f'geom{g}'}"
        size = model.geom_size[g]
        color = (np.clip(model.geom_rgba[g], 0, 1) * 255).astype(np.uint8)
        rec.log(path, rr.Transform3D(translation=model.geom_pos[g],
                                     quaternion=rr.Quaternion(xyzw=wxyz_to_xyzw(model.geom_quat[g]))),
                static=True)
        kind = model.geom_type[g]
        shape: rr.Boxes3D | rr.Capsules3D | rr.Cylinders3D | rr.Ellipsoids3D
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            shape = rr.Boxes3D(half_sizes=[size], colors=[color], fill_mode="solid")
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            shape = rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]],
                                  translations=[[0, 0, -size[1]]], colors=[color])
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            shape = rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[color],
                                   fill_mode="solid")
        elif kind in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_ELLIPSOID):
            radii = [size[0]] * 3 if kind == mujoco.mjtGeom.mjGEOM_SPHERE else size
            shape = rr.Ellipsoids3D(half_sizes=[radii], colors=[color], fill_mode="solid")
        else:
            continue
        rec.log(path, shape, static=True)


def _ring(foot: Foot, sole: Sole, z: float) -> np.ndarray:
    """A sole's outline as a closed line strip at height z."""
    c = corners(foot, sole)
    return np.c_[np.vstack([c, c[:1]]), np.full(5, z)]


def _tabs(extra: tuple[str, ...]) -> list[tuple[str, tuple[str, ...]]]:
    """TABS with ``extra`` plots in the last tab."""
    return [(tab, names + (extra if k == len(TABS) - 1 else ()))
            for k, (tab, names) in enumerate(TABS)]


def _blueprint(ranges: dict[str, tuple[float, float]], extra: tuple[str, ...] = ()
               ) -> rrb.Blueprint:
    """The 3-D view, its eye following the pelvis, beside the plots in tabs (TABS).

    ``ranges``: each plot's y range, with room above the data for its legend
    (:func:`_ranges`); ``extra``: plots for the last tab.
    """
    def plots(names: tuple[str, ...]) -> list[rrb.TimeSeriesView]:
        return [rrb.TimeSeriesView(origin=f"/plots/{p}", name=TITLES.get(p, p),
                                   axis_y=rrb.ScalarAxis(range=ranges[p]) if p in ranges
                                   else None,
                                   plot_legend=rrb.PlotLegend("RightTop")) for p in names]

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Tabs(  # the video tab is filled by --video or `pushsim render`
                rrb.Spatial3DView(origin="/", contents=["/world/**", "/robot/**"],
                                  name="robot",
                                  eye_controls=rrb.EyeControls3D(
                                      eye_up=(0.0, 0.0, 1.0),
                                      tracking_entity="/robot/pelvis")),
                rrb.Spatial2DView(origin="/video", name="video"),
                rrb.TextLogView(origin="/fall", name="why it fell"),  # a fall's causes
                active_tab=0,
            ),
            rrb.Tabs(*[rrb.Vertical(*plots(names), name=tab) for tab, names in _tabs(extra)],
                     active_tab=0),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


class _Series(NamedTuple):
    path: str  # under plots/<panel>/
    t: np.ndarray
    values: np.ndarray
    color: palette.RGB
    name: str


def _plot_series(trace, extra, trunk: np.ndarray) -> list[_Series]:
    """Every plotted series, in the figures' colours (:mod:`pushsim.sim.outputs.palette`)."""
    t = trace.t
    axes = {"x": palette.AXIS_X, "y": palette.AXIS_Y, "z": palette.AXIS_Z}
    out = [_Series(f"force/{a}", t, trace.force[:, i], axes[a], a) for i, a in enumerate("xyz")]
    for panel, arr in (("inclination_error", trace.dx), ("virtual_zmp", trace.virt)):
        out += [_Series(f"{panel}/{a}", t, arr[:, i], axes[a], a) for i, a in enumerate("xy")]
    for i, a in enumerate("xy"):
        out += [_Series(f"zmp_{a}/reference", t, trace.p_ref[:, i], palette.ZMP_REFERENCE,
                        "reference (plan)"),
                _Series(f"zmp_{a}/modified", t, trace.p_mod[:, i], palette.ZMP_MODIFIED,
                        "modified"),
                _Series(f"zmp_{a}/measured", t, extra.p_meas[:, i], palette.ZMP_MEASURED,
                        "measured (F/T)")]
        if trace.shadows:  # each push's plan without it, one series broken between them
            runs = [(np.asarray(s_t), np.asarray(s_ref)[:, i])
                    for s_t, s_ref, *_ in trace.shadows.values()]
            st = np.concatenate([np.r_[r_t, r_t[-1] + 1e-6] for r_t, _ in runs if len(r_t)])
            sv = np.concatenate([np.r_[r_v, np.nan] for r_t, r_v in runs if len(r_t)])
            out.append(_Series(f"zmp_{a}/unpushed", st, sv, palette.UNPUSHED,
                               "unpushed (shadow)"))
    out += [_Series(f"footstep_change/{a}", t, trace.delta[:, i], axes[a], a)
            for i, a in enumerate("xy")]
    out += [_Series("foot_x/left", t, trace.feet[:, 0, 0], palette.LEFT, "left"),
            _Series("foot_x/right", t, trace.feet[:, 1, 0], palette.RIGHT, "right")]
    rp = trace.replans
    if rp:
        t_rp, names = rp.column("t"), rp.column("status")
        out += [_Series("qp/solve_ms", t_rp, rp.column("solve_ms"),
                        palette.AXIS_X, "solve [ms]"),
                _Series("qp/status", t_rp, np.array([STATUS_CODE.get(s, 3) for s in names],
                                                    float), palette.AXIS_Y,
                        "status (0 solved, 1 relaxed, 2 failed)")]
    if len(trunk):  # the hip strategy's trunk turn [rad]
        out += [_Series(f"trunk/{a}", t, trunk[:, i], axes["xy"[i]], a)
                for i, a in enumerate(("roll", "pitch"))]
    return out


def _ranges(series: list[_Series], extra: tuple[str, ...] = ()
            ) -> dict[str, tuple[float, float]]:
    """Each plot's y range: its data below, its legend's height free above it.

    The legend (top right) needs LEGEND_ROW per entry; the plot is TAB_HEIGHT shared by
    its tab's plots, less PLOT_CHROME (title and time axis).
    """
    values: dict[str, list[tuple[float, float]]] = {}  # each series' (least, greatest)
    names: dict[str, set[str]] = {}
    for s in series:
        v = s.values[np.isfinite(s.values)]  # a copy: only its range is kept
        release(s.values)  # a long run's records go back to their files (pushsim.sim.plants.spool)
        if v.size:
            panel = s.path.split("/")[0]
            values.setdefault(panel, []).append((float(v.min()), float(v.max())))
            names.setdefault(panel, set()).add(s.name)
    shown = {p: len(names) for _, names in _tabs(extra) for p in names}  # plots in its tab
    out = {}
    for panel, vs in values.items():
        lo, hi = min(v[0] for v in vs), max(v[1] for v in vs)
        if hi - lo < 1e-9:  # flat (no push, say): that value mid-plot
            lo, hi = lo - 1.0, hi + 1.0
        span = hi - lo
        height = TAB_HEIGHT / shown.get(panel, 1) - PLOT_CHROME
        room = min((LEGEND_ROW * len(names[panel]) + LEGEND_PAD) / height, 0.7)
        lo -= 0.05 * span
        out[panel] = (lo, lo + 1.05 * span / (1.0 - room))
    return out


def recording(name: str, seed: int) -> rr.RecordingStream:
    """The run's recording stream: one id per scenario and seed.

    Later additions such as the video (:func:`pushsim.sim.outputs.video.add_to_rrd`) join
    the same recording.
    """
    return rr.RecordingStream("pushsim", recording_id=f"{name}-seed{seed}")


def _markers(rec: rr.RecordingStream, t_pose: np.ndarray, at: np.ndarray, trace, extra
             ) -> None:
    """The ZMPs, the DCM and the CoM as pins: a ball PIN high on a stem from the floor.

    ``at``: each pose's index into the trace. A marker with no value (the measured ZMP
    with both feet in the air) has no pin in that frame.
    """
    time = [rr.TimeColumn("sim_time", duration=t_pose)]
    for name, arr, color in (("zmp/reference", trace.p_ref, palette.ZMP_REFERENCE),
                             ("zmp/modified", trace.p_mod, palette.ZMP_MODIFIED),
                             ("zmp/measured", extra.p_meas, palette.ZMP_MEASURED),
                             ("dcm", trace.xi_act, palette.DCM),
                             ("com", extra.com[:, :2], palette.COM)):
        xy = np.asarray(arr)[at, :2]
        ok = np.all(np.isfinite(xy), axis=1)
        n = int(ok.sum())
        top = np.c_[xy[ok], np.full(n, PIN)]
        rec.send_columns(f"world/{name}", indexes=time, columns=rr.Points3D.columns(
            positions=top, colors=[color] * n, radii=np.full(n, MARKER_RADIUS)
        ).partition(ok.astype(int)))
        stems = np.stack([np.c_[xy[ok], np.zeros(n)], top], axis=1)
        rec.send_columns(f"world/{name}/stem", indexes=time, columns=rr.LineStrips3D.columns(
            strips=stems, colors=[color] * n, radii=np.full(n, STEM_RADIUS)
        ).partition(ok.astype(int)))
        rec.flush()
        release(arr)


def _body_poses(model: mujoco.MjModel, qpos: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(xpos, xquat, xipos) of every body for each configuration (forward kinematics)."""
    data = mujoco.MjData(model)
    n = len(qpos)
    xpos, xquat = np.zeros((n, model.nbody, 3)), np.zeros((n, model.nbody, 4))
    xipos = np.zeros((n, model.nbody, 3))
    for k, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        xpos[k], xquat[k], xipos[k] = data.xpos, data.xquat, data.xipos
    return xpos, xquat, xipos


def write_rrd(path: Path, scenario, model: mujoco.MjModel, trace, extra,
              analysis: dict | None = None) -> Path:
    """Write ``path`` from a whole-body run's trace and records.

    ``extra.qpos``: (t, qpos) at 125 Hz, whose forward kinematics in ``model`` (the
    simulator's: its payload moves the pushed body's CoM) are the logged body poses;
    ``analysis``: a fall's causes (:func:`pushsim.sim.outputs.fall.analyse`), logged as
    text at ``fall/why``.
    """
    rec = recording(scenario.name, scenario.seed)
    trunk = getattr(extra, "trunk", np.zeros((0, 2)))
    series = _plot_series(trace, extra, trunk)
    more = ("trunk",) if len(trunk) else ()
    rec.save(str(path), default_blueprint=_blueprint(_ranges(series, more), more))
    _geoms(rec, model)
    feet = trace.feet.reshape(-1, 2) if len(trace.feet) else np.zeros((1, 2))
    lo, hi = feet.min(axis=0) - FLOOR_MARGIN, feet.max(axis=0) + FLOOR_MARGIN
    release(feet)
    rec.log("world/floor", rr.Boxes3D(half_sizes=[[*(hi - lo) / 2, 0.0005]],
                                      centers=[[*(hi + lo) / 2, -0.0005]],
                                      colors=[[200, 200, 200]]), static=True)
    for s in series:  # time series; a NaN breaks the line
        if np.any(np.isfinite(s.values)):
            rec.log(f"plots/{s.path}", rr.SeriesLines(colors=[s.color], names=[s.name]),
                    static=True)
            for c in range(0, len(s.t), SERIES_CHUNK):  # a chunk at a time (memory)
                rec.send_columns(f"plots/{s.path}", indexes=[rr.TimeColumn(
                    "sim_time", duration=s.t[c:c + SERIES_CHUNK])],
                    columns=rr.Scalars.columns(scalars=s.values[c:c + SERIES_CHUNK]))
                rec.flush()  # else the stream holds every series until the end
                release(s.t, s.values)
    # robot body transforms, from the configurations' forward kinematics, a chunk at a time
    q_t, q = extra.qpos
    t_pose, q_pose = np.asarray(q_t)[::POSE_STRIDE], np.asarray(q)[::POSE_STRIDE]
    bodies = [model.body(p.body).id for p in scenario.push]
    origins = np.zeros((len(t_pose), len(bodies), 3))  # the pushed bodies' CoM
    for c in range(0, len(t_pose), POSE_CHUNK):
        xpos, xquat, xipos = _body_poses(model, q_pose[c:c + POSE_CHUNK])
        time = [rr.TimeColumn("sim_time", duration=t_pose[c:c + POSE_CHUNK])]
        for b in range(1, model.nbody):
            rec.send_columns(f"robot/{model.body(b).name}", indexes=time,
                             columns=rr.Transform3D.columns(
                                 translation=xpos[:, b], quaternion=xquat[:, b][:, [1, 2, 3, 0]]))
        origins[c:c + POSE_CHUNK] = xipos[:, bodies]
        rec.flush()
        release(q)
    t = trace.t
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    at = np.minimum(np.round(t_pose / dt).astype(int), max(len(t) - 1, 0))
    _markers(rec, t_pose, at, trace, extra)
    # push arrows, the support polygon and the footsteps at the pose rate, each logged
    # when it changes
    sole = Sole()
    plans = trace.plans
    j, shown, pushing, support = 0, -1, True, None  # (no push at first: one Clear)
    for k, tk in enumerate(t_pose):
        i = int(at[k])
        if k % POSE_CHUNK == POSE_CHUNK - 1:
            rec.flush()
            release(trace.force, trace.feet)
        rec.set_time("sim_time", duration=float(tk))
        f = trace.force[i] * 1e-3  # the arrow ends at the body's CoM, where the force acts
        if np.linalg.norm(f) > 1e-9:
            rec.log("world/push", rr.Arrows3D(origins=origins[k] - f, vectors=[f] * len(bodies),
                                              colors=[palette.PUSH], radii=[0.012]))
            pushing = True
        elif pushing:
            rec.log("world/push", rr.Clear(recursive=False))
            pushing = False
        if support is None or not np.array_equal(trace.feet[i], support):
            support = trace.feet[i].copy()
            ring = polygon((Foot(*support[0]), Foot(*support[1])), sole)
            rec.log("world/support", rr.LineStrips3D([np.c_[np.vstack([ring, ring[:1]]),
                                                            np.full(len(ring) + 1, 0.001)]],
                                                     colors=[palette.SUPPORT], radii=[0.003]))
        while j + 1 < len(plans) and plans[j + 1][0] <= tk:
            j += 1
        if plans and j != shown:  # a new plan in force: its footsteps
            shown = j
            after, before = plan_footsteps(plans[j][1])
            moved = [_ring(foot, sole, 0.004) for foot in after]
            nominal = [_ring(foot, sole, 0.002) for foot in before]
            empty = np.zeros((0, 2, 3), np.float32)
            rec.log("world/footsteps/modified", rr.LineStrips3D(
                moved or empty, colors=[palette.FOOTSTEP_MODIFIED], radii=[0.006]))
            rec.log("world/footsteps/nominal", rr.LineStrips3D(
                nominal or empty, colors=[palette.FOOTSTEP_NOMINAL], radii=[0.004]))
    _fall_log(rec, analysis)
    rec.flush()
    rec.disconnect()
    return path


def _fall_log(rec: rr.RecordingStream, analysis: dict | None) -> None:
    """A fall's causes (:mod:`pushsim.sim.outputs.fall`) as text entries at their times."""
    if not analysis:
        return
    for e in analysis["events"]:
        rec.set_time("sim_time", duration=e["t"])
        rec.log("fall/why", rr.TextLog(f"{e['cause']}: {e['detail']}", level="WARN"))
    rec.set_time("sim_time", duration=analysis["fall"]["t"])
    rec.log("fall/why", rr.TextLog(f"fell: {analysis['fall']['reason']}", level="ERROR"))
