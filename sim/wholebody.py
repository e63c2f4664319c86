"""The whole-body loop: MuJoCo at 1 kHz, stabilizer + IK at 500 Hz, re-plans every 10 ms.

Per control tick (2 physics steps):

1. :class:`sim.walker.Walker` — phase bookkeeping, re-plans, the ZMP reference;
2. sensors only (:mod:`sim.sensors`): IMU inclination, ankle F/T, encoders;
3. stabilizer (36) on the inclination error ``Delta x = (-h pitch, h roll)`` (the
   paper's Fig. 4), saturation to the support polygon, virtual ZMP (37) into the
   desired model;
4. feet: stance feet at their footholds, tilted by the ankle damping control so
   that the measured centre of pressure follows the modified ZMP
   (:class:`FootCompliance`); the swing foot on :class:`sim.swing.Swing`;
5. IK (:class:`sim.ik.WholeBodyIK`): desired CoM, upright pelvis and torso, feet,
   posture -> joint targets for the position servos.

The true state is read only for the log and the verdicts. Fall criterion:
pelvis below 0.5 m or trunk tilted more than 45 degrees.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import NamedTuple

import mujoco
import numpy as np

from planner.gait import LEFT, RIGHT
from planner.support import Foot, Sole, polygon, project
from sim.estimator import ComEstimator
from sim.ik import WholeBodyIK, yaw_between
from sim.lip import RunResult, Trace, options_of, timing_of
from sim.model import home_data, load_model
from sim.planner_process import Mode, PlannerClient
from sim.rerun_log import POSE_EVERY
from sim.scenario import Scenario
from sim.sensors import FootWrench, SensorMap
from sim.swing import Swing
from sim.walker import Walker, shadow
from stabilizer.laws import Gains, stabilize

G = 9.81
CONTROL_EVERY = 2  # physics steps per control tick (1 kHz / 500 Hz)
FALL_HEIGHT = 0.5  # [m] pelvis height below which the robot has fallen
FALL_TILT = math.radians(45.0)  # trunk tilt beyond which it has fallen
SIDE_NAME = {LEFT: "left", RIGHT: "right"}


class WholeBodyParams(NamedTuple):
    """Controller settings of the whole-body loop, with why each is what it is.

    Attributes:
        plan_margin: The planner plans the ZMP inside the soles shrunk by this [m], so
            that the stabilizer has room to move it: with the full sole the plan puts
            the ZMP 3 cm from the outer edge when walking in place and every model
            error tips the robot over it.
        stab_margin: The modified ZMP is saturated to the soles shrunk by this [m].
        alpha: Second pole of the stabilizer [1/s] (None: omega; stabilizer/README.md).
        damping: Ankle damping D of :class:`FootCompliance` [N·m·s/rad].
        velocity_filter: Time constant of the CoM-velocity estimate's low-pass [s].
    """

    plan_margin: float = 0.03
    stab_margin: float = 0.01
    alpha: float | None = 8.0
    damping: float = 150.0
    velocity_filter: float = 0.02


class FootCompliance:
    """Ankle damping control: tilt a loaded foot until its CoP follows the desired one.

    ``theta' = f_z (p_des - p_meas) / D - theta / T`` per axis (pitch from x, roll
    from y with the sign that presses the side the CoP must move to), the tilt
    limited to ``max_tilt``. D [N·m·s/rad] sets how fast a CoP error of 1 cm under
    full weight (8.3 N·m) tilts the foot; T [s] returns an unloaded foot to flat.
    """

    def __init__(self, damping: float = 150.0, recover: float = 0.3,
                 max_tilt: float = math.radians(8.0)):
        self.damping, self.recover, self.max_tilt = damping, recover, max_tilt
        self.tilt = {LEFT: np.zeros(2), RIGHT: np.zeros(2)}  # (roll, pitch) [rad]

    def update(self, side: int, wrench: FootWrench, p_des: np.ndarray | None, dt: float,
               yaw: float = 0.0) -> np.ndarray:
        """Advance one foot's tilt by dt toward CoP ``p_des`` (None: relax); (roll, pitch).

        Roll and pitch are about the foot's own axes, so the world-frame CoP error is
        first turned by the foot's ``yaw``.
        """
        th = self.tilt[side]
        rate = -th / self.recover
        if p_des is not None and wrench.loaded:
            c, s = math.cos(yaw), math.sin(yaw)
            e = p_des - wrench.cop
            err = np.array([c * e[0] + s * e[1], -s * e[0] + c * e[1]])
            rate = rate + wrench.force_z * np.array([-err[1], err[0]]) / self.damping
        self.tilt[side] = np.clip(th + rate * dt, -self.max_tilt, self.max_tilt)
        return self.tilt[side]


class WholeBodyTrace(NamedTuple):
    """Extra per-tick records of the whole-body run (next to the common Trace)."""

    p_meas: np.ndarray  # (N, 2) measured ZMP from the F/T sensors (nan when airborne)
    com: np.ndarray  # (N, 3) true CoM
    tilt: np.ndarray  # (N, 2) measured roll, pitch
    com_des: np.ndarray  # (N, 2) desired model's CoM
    com_ik: np.ndarray  # (N, 3) the IK reference's CoM
    com_est: np.ndarray  # (N, 2) the estimator's CoM
    tick_ms: np.ndarray  # control-tick time (sensors + stabilizer + IK) [ms], planner excluded
    landing_error: np.ndarray  # (steps,) touch-down vs its foothold [m], seen from the stance foot
    landing_drift: np.ndarray  # (steps,) true touch-down vs the planned foothold, world [m]
    poses: tuple  # (t, xpos, xquat, xipos) of every body at 33 Hz, for the Rerun log
    planner_faults: int = 0  # planner process deaths or stalls (each followed by a restart)
    planner_restarts: int = 0
    latency_ms: np.ndarray = np.zeros(0)  # realtime mode: request -> plan applied [ms]


def _desired_cops(walker: Walker, p_mod: np.ndarray, sole: Sole
                  ) -> dict[int, np.ndarray | None]:
    """Per-foot CoP targets realizing the modified ZMP.

    The stance foot takes it all in single support; in double support each foot's
    target is its ankle point shifted by the stabilizer's offset, clipped to its sole.
    """
    ph = walker.phase
    if ph.kind == "ss":
        return {ph.stance: p_mod, -ph.stance: None}
    offset = p_mod - walker.p_ref
    out: dict[int, np.ndarray | None] = {}
    for side in (LEFT, RIGHT):
        foot = walker.feet[side]
        out[side] = project(foot.xy + offset, polygon((foot,), sole))
    return out


def run_mujoco(scenario: Scenario, progress: Callable[[float], None] | None = None,
               stabilizer_on: bool = True, shadows: bool = True, compliance_on: bool = True,
               params: WholeBodyParams = WholeBodyParams(), planner_mode: Mode = "lockstep",
               fault_at: float | None = None) -> tuple[RunResult, WholeBodyTrace]:
    """Run a scenario on the whole-body robot (planner in this process).

    ``stabilizer_on`` / ``compliance_on`` False switch off (36)-(37) or the ankle
    damping control, for ablations and diagnosis. ``planner_mode``: see
    :mod:`sim.planner_process`; ``fault_at`` kills the planner process at that
    simulated time (fault injection: the run must go on).
    """
    wall0 = time.perf_counter()
    model = load_model()
    data = home_data(model)
    mujoco.mj_forward(model, data)
    sensors = SensorMap(model)
    ik = WholeBodyIK()
    h = ik.com_height
    omega = math.sqrt(G / h)
    timing = timing_of(scenario)
    opts = options_of(scenario, omega, sole=Sole(margin=params.plan_margin))
    full_sole = Sole(margin=params.stab_margin)
    gains = Gains.from_poles(omega, params.alpha)
    com0 = data.subtree_com[1][:2].copy()
    client = PlannerClient(timing, opts, planner_mode)
    walker = Walker(timing, opts, gains.alpha, feet=(Foot(0.0, 0.09), Foot(0.0, -0.09)),
                    planner=client)
    walker.des = walker.des._replace(x=com0.copy())
    compliance = FootCompliance(params.damping)
    swing: Swing | None = None
    swing_step = None
    dt_c = CONTROL_EVERY * model.opt.timestep
    n = int(round(scenario.duration / dt_c))
    pushes = scenario.push
    push_bodies = [model.body(p.body).id for p in pushes]
    pending = list(range(len(pushes))) if shadows else []
    shadow_runs: dict[int, tuple] = {}
    pelvis, torso = model.body("pelvis").id, model.body("torso").id
    rec = {k: np.full((n, 2), np.nan) for k in ("p_ref", "p_mod", "virt", "dx", "xi_act",
                                                "xi_des", "delta", "p_meas", "tilt")}
    force_rec = np.zeros((n, 3))
    feet_rec = np.zeros((n, 2, 2))
    com_rec = np.zeros((n, 3))
    com_ik_rec = np.zeros((n, 3))
    est_rec = np.zeros((n, 2))
    des_rec = np.zeros((n, 2))
    fell, fall_time, fall_reason, last = False, None, None, n
    estimator = ComEstimator(params.velocity_filter)
    tick_ms: list[float] = []
    pose_t: list[float] = []
    pose_rec: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    landing_err: list[float] = []
    drift: list[float] = []
    soles = {LEFT: model.site("left_sole_site").id, RIGHT: model.site("right_sole_site").id}
    wall_start = time.perf_counter()
    try:
        for k in range(n):
            t = k * dt_c
            if fault_at is not None and t >= fault_at and client.process is not None:
                client.process.kill()
                fault_at = None
            if planner_mode == "realtime":  # pace the simulation to the wall clock
                ahead = t - (time.perf_counter() - wall_start)
                if ahead > 0:
                    time.sleep(ahead)
            while pending and pushes[pending[0]].t <= t + 1e-9:
                i = pending.pop(0)
                shadow_runs[i] = shadow(walker, t, 2.0 * timing.step_time, dt_c)
            steps_before = walker.steps_taken
            p_ref = walker.tick(t)
            if walker.steps_taken > steps_before:  # a touch-down: leg odometry re-bases it
                side = timing.swing(walker.steps_taken - 1)
                planned = walker.feet[side]
                idx = {LEFT: 0, RIGHT: 1}
                seen = walker.feet[-side].xy + estimator.sole_offset(idx[-side], idx[side])
                landing_err.append(float(np.linalg.norm(seen - planned.xy)))
                drift.append(float(np.linalg.norm(data.site_xpos[soles[side]][:2] - planned.xy)))
                walker.feet[side] = Foot(float(seen[0]), float(seen[1]), planned.yaw)
            tick0 = time.perf_counter()
            r = sensors.read(data)
            ph = walker.phase
            if ph.kind == "ss":
                weights = [1.0 if ph.stance == LEFT else 0.0, 1.0 if ph.stance == RIGHT else 0.0]
            else:
                fl, fr = r.left.force_z, r.right.force_z
                weights = [fl, fr] if fl + fr > 1.0 else [0.5, 0.5]
            x_est, v_est = estimator.update(r.quat, r.q, [walker.feet[LEFT].xy,
                                                          walker.feet[RIGHT].xy], weights, dt_c)
            dx = walker.des.x - x_est
            dv = walker.des.v - v_est
            poly = polygon(walker.support(), full_sole)
            if stabilizer_on:
                out = stabilize(gains, dx, dv, p_ref, poly)
                virt, p_mod = out.virt, out.modified
            else:
                virt, p_mod = np.zeros(2), p_ref.copy()
            walker.advance(virt, dt_c)
            # feet
            ph = walker.phase
            cops = _desired_cops(walker, p_mod, full_sole) if compliance_on else \
                {LEFT: None, RIGHT: None}
            targets = {}
            for side in (LEFT, RIGHT):
                foot = walker.feet[side]
                wrench = r.left if side == LEFT else r.right
                if ph.kind == "ss" and side == -ph.stance:
                    if swing is None or swing_step != ph.step:
                        swing, swing_step = Swing(np.array([foot.x, foot.y, foot.yaw]), ph.t0,
                                                  ph.t1), ph.step
                    goal = walker.plan.landing(ph.step) or foot
                    xyyaw, z = swing.step(t, np.array([goal.x, goal.y, goal.yaw]), dt_c)
                    compliance.update(side, wrench, None, dt_c)
                    targets[SIDE_NAME[side]] = (np.array([xyyaw[0], xyyaw[1], z]), xyyaw[2],
                                                0.0, 0.0)
                else:
                    roll, pitch = compliance.update(side, wrench, cops[side], dt_c, foot.yaw)
                    targets[SIDE_NAME[side]] = (np.array([foot.x, foot.y, 0.0]), foot.yaw, roll,
                                                pitch)
            yaw = yaw_between(targets["left"][1], targets["right"][1])  # follows the swing
            ik.solve(walker.des.x, targets, yaw, dt_c)
            data.ctrl[:] = ik.joint_targets()
            tick_ms.append(1e3 * (time.perf_counter() - tick0))
            # record (true state for the log only)
            com = data.subtree_com[1].copy()
            mujoco.mj_subtreeVel(model, data)
            com_vel = data.subtree_linvel[1].copy()
            f = np.sum([p.force(t) for p in pushes], axis=0) if pushes else np.zeros(3)
            rec["p_ref"][k], rec["p_mod"][k], rec["virt"][k], rec["dx"][k] = p_ref, p_mod, virt, dx
            rec["xi_act"][k] = com[:2] + com_vel[:2] / omega
            rec["xi_des"][k] = walker.des.dcm(omega)
            rec["delta"][k] = walker.plan.delta
            rec["p_meas"][k], rec["tilt"][k] = r.zmp, (r.roll, r.pitch)
            force_rec[k], com_rec[k] = f, com
            com_ik_rec[k], est_rec[k], des_rec[k] = ik.com_position(), x_est, walker.des.x
            feet_rec[k] = [walker.feet[LEFT].xy, walker.feet[RIGHT].xy]
            if k % POSE_EVERY == 0:
                pose_t.append(t)
                pose_rec.append((data.xpos.copy(), data.xquat.copy(), data.xipos.copy()))
            z_pelvis = data.xpos[pelvis][2]
            tilt = math.acos(max(-1.0, min(1.0, data.xmat[torso][8])))
            if z_pelvis < FALL_HEIGHT or tilt > FALL_TILT or not np.all(np.isfinite(data.qpos)):
                fell, fall_time, last = True, t, k + 1
                fall_reason = (f"pelvis at {z_pelvis:.2f} m (< {FALL_HEIGHT} m)" if z_pelvis
                               < FALL_HEIGHT else f"trunk tilted {math.degrees(tilt):.0f} deg "
                               f"(> {math.degrees(FALL_TILT):.0f})")
                break
            for _ in range(CONTROL_EVERY):
                data.xfrc_applied[:] = 0.0
                for p, b in zip(pushes, push_bodies, strict=True):
                    data.xfrc_applied[b, :3] += p.force(data.time)
                mujoco.mj_step(model, data)
            if progress is not None and k % 50 == 0:
                progress(t)
    finally:
        client.close()
    sl = slice(0, last)
    trace = Trace(np.arange(last) * dt_c, force_rec[sl],
                  *(rec[key][sl] for key in ("p_ref", "p_mod", "virt", "dx", "xi_act", "xi_des")),
                  feet_rec[sl], rec["delta"][sl], walker.replans, walker.plans, shadow_runs)
    extra = WholeBodyTrace(rec["p_meas"][sl], com_rec[sl], rec["tilt"][sl], des_rec[sl],
                           com_ik_rec[sl], est_rec[sl], np.array(tick_ms), np.array(landing_err),
                           np.array(drift),
                           (np.array(pose_t), *(np.array([p[i] for p in pose_rec])
                                                for i in range(3))))
    result = RunResult(trace, fell, fall_time, fall_reason, walker.steps_taken,
                       time.perf_counter() - wall0, walker.planner.solver_name,
                       float(np.sum(model.body_mass)))
    extra = extra._replace(planner_faults=client.faults, planner_restarts=client.restarts,
                           latency_ms=1e3 * np.array(client.latencies))
    return result, extra
