"""run.rrd: the run in the Rerun viewer, written headless after the run from its records.

Logged after the run rather than during it, so that logging costs the control
loop nothing but storing body poses at 33 Hz. Entities (timeline ``sim_time``):

* ``robot/<body>``: per-body transforms; ``robot/<body>/<geom>``: the visual geoms
  as primitives (MuJoCo has no Rerun importer);
* ``world/push``: the push force as an arrow at the body it acts on (1 mm per N);
* ``world/zmp/{reference,modified,measured}``, ``world/dcm``, ``world/com``: ground
  projections; ``world/support``: the support polygon; ``world/footsteps/modified``
  and ``.../nominal``: the plan in force's footsteps as sole rectangles, after and
  before its footstep change;
* ``plots/...``: the paper's Fig. 7 series — force, inclination error, virtual ZMP,
  ZMP x and y (reference, modified, measured), footstep change, foot x — and the QP's
  solve time and status (0 solved, 1 relaxed, 2 failed).

A default blueprint opens on the 3-D view beside the plots, with the video (entity
``video``, added by :func:`pushsim.sim.outputs.video.add_to_rrd`) in a tab behind it.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pushsim.planner.support import Foot, Sole, corners, polygon
from pushsim.sim.conventions import wxyz_to_xyzw
from pushsim.sim.outputs.records import plan_footsteps

STATUS_CODE = {"solved": 0, "full_sole": 0.5, "relaxed": 1, "failed": 2}  # 0.5: strict, full soles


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


def _series(rec: rr.RecordingStream, path: str, t: np.ndarray, values: np.ndarray) -> None:
    ok = np.isfinite(values)
    if np.any(ok):
        rec.send_columns(path, indexes=[rr.TimeColumn("sim_time", duration=t[ok])],
                         columns=rr.Scalars.columns(scalars=values[ok]))


def _blueprint(extra: tuple[str, ...] = ()) -> rrb.Blueprint:
    plots = ["force", "inclination_error", "virtual_zmp", "zmp_x", "zmp_y", "footstep_change",
             "foot_x", "qp", *extra]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Tabs(  # the video tab is filled by --video or `pushsim render`
                rrb.Spatial3DView(origin="/", contents=["/world/**", "/robot/**"],
                                  name="robot"),
                rrb.Spatial2DView(origin="/video", name="video"),
                rrb.TextLogView(origin="/fall", name="why it fell"),  # a fall's causes
                active_tab=0,
            ),
            rrb.Vertical(*[rrb.TimeSeriesView(origin=f"/plots/{p}", name=p) for p in plots]),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def recording(name: str, seed: int) -> rr.RecordingStream:
    """The run's recording stream: one id per scenario and seed.

    Later additions such as the video (:func:`pushsim.sim.outputs.video.add_to_rrd`) join
    the same recording.
    """
    return rr.RecordingStream("pushsim", recording_id=f"{name}-seed{seed}")


def write_rrd(path: Path, scenario, model: mujoco.MjModel, trace, extra,
              analysis: dict | None = None) -> Path:
    """Write ``path`` from a whole-body run's trace and records.

    ``extra.poses``: (t, xpos, xquat, xipos) of every body at the pose rate;
    ``analysis``: a fall's causes (:func:`pushsim.sim.outputs.fall.analyse`), logged as
    text at ``fall/why``.
    """
    rec = recording(scenario.name, scenario.seed)
    trunk = getattr(extra, "trunk", np.zeros((0, 2)))
    rec.save(str(path), default_blueprint=_blueprint(("trunk",) if len(trunk) else ()))
    _geoms(rec, model)
    rec.log("world/floor", rr.Boxes3D(half_sizes=[[3.0, 3.0, 0.0005]], centers=[[0, 0, -0.0005]],
                                      colors=[[200, 200, 200]]), static=True)
    t = trace.t
    # time series (the paper's Fig. 7)
    for i, a in enumerate("xyz"):
        _series(rec, f"plots/force/{a}", t, trace.force[:, i])
    for i, a in enumerate("xy"):
        _series(rec, f"plots/inclination_error/{a}", t, trace.dx[:, i])
        _series(rec, f"plots/virtual_zmp/{a}", t, trace.virt[:, i])
        _series(rec, f"plots/footstep_change/{a}", t, trace.delta[:, i])
        for name, arr in (("reference", trace.p_ref), ("modified", trace.p_mod),
                          ("measured", extra.p_meas)):
            _series(rec, f"plots/zmp_{a}/{name}", t, arr[:, i])
    for i, (s_t, s_ref, *_) in (trace.shadows or {}).items():  # what the plan was without it
        for j, a in enumerate("xy"):
            _series(rec, f"plots/zmp_{a}/unpushed/push_{i}", np.asarray(s_t), s_ref[:, j])
    for i, a in enumerate(("roll", "pitch")):  # the hip strategy's trunk turn [rad]
        if len(trunk):
            _series(rec, f"plots/trunk/{a}", t, trunk[:, i])
    _series(rec, "plots/foot_x/left", t, trace.feet[:, 0, 0])
    _series(rec, "plots/foot_x/right", t, trace.feet[:, 1, 0])
    rp = trace.replans
    if rp:
        t_rp = np.array([r.t for r in rp])
        _series(rec, "plots/qp/solve_ms", t_rp, np.array([r.solve_ms for r in rp]))
        _series(rec, "plots/qp/status", t_rp, np.array([STATUS_CODE.get(r.status, 3)
                                                          for r in rp], float))
    # robot body transforms
    t_pose, xpos, xquat, xipos = extra.poses
    for b in range(1, model.nbody):
        rec.send_columns(f"robot/{model.body(b).name}",
                         indexes=[rr.TimeColumn("sim_time", duration=t_pose)],
                         columns=rr.Transform3D.columns(
                             translation=xpos[:, b], quaternion=xquat[:, b][:, [1, 2, 3, 0]]))
    # ground projections, push arrows, support polygon and footsteps at the pose rate
    sole = Sole()
    plans = trace.plans
    j = 0
    bodies = [model.body(p.body).id for p in scenario.push]
    for k, tk in enumerate(t_pose):
        i = min(int(round(tk / (t[1] - t[0]))), len(t) - 1) if len(t) > 1 else 0
        rec.set_time("sim_time", duration=float(tk))
        for name, arr, color in (("reference", trace.p_ref, (30, 120, 255)),
                                 ("modified", trace.p_mod, (255, 140, 0)),
                                 ("measured", extra.p_meas, (220, 30, 30))):
            if np.all(np.isfinite(arr[i])):
                rec.log(f"world/zmp/{name}", rr.Points3D([[*arr[i], 0.002]], colors=[color],
                                                         radii=[0.012]))
        rec.log("world/dcm", rr.Points3D([[*trace.xi_act[i], 0.002]], colors=[(0, 170, 0)],
                                         radii=[0.012]))
        rec.log("world/com", rr.Points3D([[*extra.com[i, :2], 0.002]], colors=[(120, 0, 160)],
                                         radii=[0.01]))
        f = trace.force[i] * 1e-3  # the arrow ends at the body's CoM, where the force acts
        if np.linalg.norm(f) > 1e-9:
            rec.log("world/push", rr.Arrows3D(origins=[xipos[k, b] - f for b in bodies],
                                              vectors=[f] * len(bodies), colors=[(255, 0, 0)]))
        else:
            rec.log("world/push", rr.Clear(recursive=False))
        left, right = Foot(*trace.feet[i, 0]), Foot(*trace.feet[i, 1])
        ring = polygon((left, right), sole)
        rec.log("world/support", rr.LineStrips3D([np.c_[np.vstack([ring, ring[:1]]),
                                                        np.full(len(ring) + 1, 0.001)]],
                                                 colors=[(0, 0, 0)]))
        while j + 1 < len(plans) and plans[j + 1][0] <= tk:
            j += 1
        if plans:
            after, before = plan_footsteps(plans[j][1])
            moved = [_ring(foot, sole, 0.003) for foot in after]
            nominal = [_ring(foot, sole, 0.002) for foot in before]
            empty = np.zeros((0, 2, 3), np.float32)
            rec.log("world/footsteps/modified", rr.LineStrips3D(moved or empty,
                                                                colors=[(30, 120, 255)]))
            rec.log("world/footsteps/nominal", rr.LineStrips3D(nominal or empty,
                                                               colors=[(150, 150, 150)]))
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
