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

import copy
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
from sim.strategy import Strategy
from sim.strategy import apply as apply_strategy
from sim.swing import Swing
from sim.walker import Walker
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
        force_damping: D of :class:`ForceDifference` [N·s/m] (None: off). Without it,
            walking on the spot the measured ZMP lagged the modified one by 40-60 ms
            through each weight transfer, the CoM overshot 3-5 mm sideways into single
            support, and the lateral modified ZMP saturated 30 % of the time (virtual
            ZMP up to 46 mm); with 1e4 the lateral virtual ZMP is 0 there.
    """

    plan_margin: float = 0.03
    stab_margin: float = 0.01
    alpha: float | None = 8.0
    damping: float = 150.0
    velocity_filter: float = 0.02
    force_damping: float | None = 1.0e4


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


class ForceDifference:
    """Foot force difference control: in double support, share the load as the ZMP asks.

    Two stiff feet on the ground make the load split statically indeterminate: the
    ankle damping moves the CoP within each foot, not the load between them, so the
    measured ZMP lags the modified one through every weight transfer. Here the
    desired split is where the modified ZMP lies between the two ankles,
    ``f_L = a f_z, f_R = (1 - a) f_z``, and the feet's height difference z follows
    ``z' = (dF_des - dF_meas) / D - z / T`` (dF = f_L - f_R), the left foot's
    reference lowered by z/2 and the right one raised by z/2. D [N·s/m] sets how
    fast a load error moves the feet (1000 N of error: 1000 / D m/s); T [s] brings z
    back to 0 in single support; |z| <= ``max_z``.
    """

    def __init__(self, damping: float, recover: float = 0.1, max_z: float = 0.02):
        self.damping, self.recover, self.max_z = damping, recover, max_z
        self.z = 0.0

    def update(self, feet: tuple[np.ndarray, np.ndarray] | None, p_mod: np.ndarray,
               f_left: float, f_right: float, dt: float) -> dict[int, float]:
        """Advance by dt; each foot's height offset [m].

        ``feet``: the (left, right) ankle points in double support, else None (relax).
        """
        rate = -self.z / self.recover
        total = f_left + f_right
        if feet is not None and total > 1.0:
            left, right = feet
            axis = left - right
            a = float(np.clip((p_mod - right) @ axis / max(axis @ axis, 1e-9), 0.0, 1.0))
            rate += ((2.0 * a - 1.0) * total - (f_left - f_right)) / self.damping
        self.z = float(np.clip(self.z + rate * dt, -self.max_z, self.max_z))
        return {LEFT: -0.5 * self.z, RIGHT: 0.5 * self.z}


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


class Controller:
    """The robot's controller for one control tick: sense, stabilize, place the feet, IK.

    It reads only sensors (:class:`sim.sensors.SensorMap`) and writes only joint
    targets; the true state never reaches it.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, scenario: Scenario,
                 params: WholeBodyParams, planner_mode: Mode, stabilizer_on: bool,
                 compliance_on: bool, model_zmp: bool = True):
        self.sensors = SensorMap(model)
        self.ik = WholeBodyIK()
        self.omega = math.sqrt(G / self.ik.com_height)
        self.timing = timing_of(scenario)
        opts = options_of(scenario, self.omega, sole=Sole(margin=params.plan_margin))
        self.sole = Sole(margin=params.stab_margin)
        self.gains = Gains.from_poles(self.omega, params.alpha)
        self.client = PlannerClient(self.timing, opts, planner_mode)
        self.walker = Walker(self.timing, opts, self.gains.alpha,
                             feet=(Foot(0.0, 0.09), Foot(0.0, -0.09)), planner=self.client,
                             model_zmp=model_zmp)
        self.walker.des = self.walker.des._replace(x=data.subtree_com[1][:2].copy())
        self.estimator = ComEstimator(params.velocity_filter)
        self.compliance = FootCompliance(params.damping)
        self.force_diff = None if params.force_damping is None else \
            ForceDifference(params.force_damping)
        self.swing: Swing | None = None
        self.swing_step: int | None = None
        self.stabilizer_on, self.compliance_on = stabilizer_on, compliance_on
        self.landing_error: list[float] = []
        self.tick_ms: list[float] = []

    def step(self, t: float, data: mujoco.MjData, dt: float) -> dict:
        """One control tick at time t; sets ``data.ctrl``; returns what it decided."""
        walker = self.walker
        steps_before = walker.steps_taken
        p_ref = walker.tick(t)
        if walker.steps_taken > steps_before:
            self._rebase()
        tick0 = time.perf_counter()
        r = self.sensors.read(data)
        x_est, v_est = self.estimator.update(
            r.quat, r.q, [walker.feet[LEFT].xy, walker.feet[RIGHT].xy], self._weights(r), dt)
        dx, dv = walker.des.x - x_est, walker.des.v - v_est
        if self.stabilizer_on:
            out = stabilize(self.gains, dx, dv, p_ref, polygon(walker.support(), self.sole))
            virt, p_mod = out.virt, out.modified
        else:
            virt, p_mod = np.zeros(2), p_ref.copy()
        walker.advance(virt, dt)
        targets = self._feet(t, r, p_mod, dt)
        yaw = yaw_between(targets["left"][1], targets["right"][1])  # follows the swing
        self.ik.solve(walker.des.x, targets, yaw, dt)
        data.ctrl[:] = self.ik.joint_targets()
        self.tick_ms.append(1e3 * (time.perf_counter() - tick0))
        return {"p_ref": p_ref, "p_mod": p_mod, "virt": virt, "dx": dx, "x_est": x_est,
                "readings": r}

    def _rebase(self) -> None:
        """Leg odometry at a touch-down: the foot is where the kinematics see it."""
        walker = self.walker
        side = self.timing.swing(walker.steps_taken - 1)
        planned = walker.feet[side]
        idx = {LEFT: 0, RIGHT: 1}
        seen = walker.feet[-side].xy + self.estimator.sole_offset(idx[-side], idx[side])
        self.landing_error.append(float(np.linalg.norm(seen - planned.xy)))
        walker.feet[side] = Foot(float(seen[0]), float(seen[1]), planned.yaw)

    def _weights(self, r) -> list[float]:
        """How much each foot anchors the CoM estimate: the stance foot, or by load."""
        ph = self.walker.phase
        if ph.kind == "ss":
            return [float(ph.stance == LEFT), float(ph.stance == RIGHT)]
        fl, fr = r.left.force_z, r.right.force_z
        return [fl, fr] if fl + fr > 1.0 else [0.5, 0.5]

    def _feet(self, t: float, r, p_mod: np.ndarray, dt: float) -> dict:
        """IK targets of both soles: stance feet tilted by the damping control, the swing."""
        walker = self.walker
        ph = walker.phase
        cops = _desired_cops(walker, p_mod, self.sole) if self.compliance_on else \
            {LEFT: None, RIGHT: None}
        lift = {LEFT: 0.0, RIGHT: 0.0}
        if self.force_diff is not None and self.compliance_on:
            both = (walker.feet[LEFT].xy, walker.feet[RIGHT].xy) if ph.kind == "ds" else None
            lift = self.force_diff.update(both, p_mod, r.left.force_z, r.right.force_z, dt)
        targets = {}
        for side in (LEFT, RIGHT):
            foot = walker.feet[side]
            wrench = r.left if side == LEFT else r.right
            if ph.kind == "ss" and side == -ph.stance:
                if self.swing is None or self.swing_step != ph.step:
                    self.swing = Swing(np.array([foot.x, foot.y, foot.yaw]), ph.t0, ph.t1)
                    self.swing_step = ph.step
                goal = walker.plan.landing(ph.step) or foot
                xyyaw, z = self.swing.step(t, np.array([goal.x, goal.y, goal.yaw]), dt)
                self.compliance.update(side, wrench, None, dt)
                targets[SIDE_NAME[side]] = (np.array([xyyaw[0], xyyaw[1], z]), xyyaw[2],
                                            0.0, 0.0)
            else:
                roll, pitch = self.compliance.update(side, wrench, cops[side], dt, foot.yaw)
                targets[SIDE_NAME[side]] = (np.array([foot.x, foot.y, lift[side]]), foot.yaw,
                                            roll, pitch)
        return targets


def _shadow(ctl: Controller, model: mujoco.MjModel, data: mujoco.MjData, t0: float,
            duration: float, dt: float) -> tuple[np.ndarray, np.ndarray, list]:
    """The whole robot's unperturbed continuation from t0: (t, p_ref, plans).

    The simulation and the controller are copied as they are at the push's start
    and run on without the push; in lockstep the planner process is forked too
    (:meth:`sim.planner_process.PlannerClient.fork`), so until the push acts the
    copy is the run, bit for bit. Unlike the two-LIP model's shadow, the robot's own everyday model
    errors (its small virtual ZMP) go on in it as in the run, so a push's response
    is what the push changed, not what walking does anyway.
    """
    client, planner = ctl.client, ctl.walker.planner
    ctl.client = ctl.walker.planner = None  # a process and a pipe do not copy
    try:
        twin = copy.deepcopy(ctl)
    finally:
        ctl.client, ctl.walker.planner = client, planner
    if client.mode == "lockstep":  # an exact copy of the planner process, request in flight
        twin.client = client.fork()
    else:  # a fresh planner: differs from the run's by solver tolerance (millimetres)
        twin.client = PlannerClient(twin.timing, twin.walker.options, "inprocess")
        if ctl.walker.pending_request is not None and twin.walker._pending is not None:
            twin.client.submit(ctl.walker.pending_request)  # the plan the run waits for
    twin.walker.planner = twin.client
    twin.walker.replans, twin.walker.plans = [], []
    shadow_data = mujoco.MjData(model)
    mujoco.mj_copyData(shadow_data, model, data)
    n = int(round(duration / dt))
    ts = t0 + dt * np.arange(n)
    refs = np.zeros((n, 2))
    try:
        for k, t in enumerate(ts):
            refs[k] = twin.step(float(t), shadow_data, dt)["p_ref"]
            if _fall(model, shadow_data) is not None:
                return ts[:k + 1], refs[:k + 1], twin.walker.plans
            shadow_data.xfrc_applied[:] = 0.0
            for _ in range(CONTROL_EVERY):
                mujoco.mj_step(model, shadow_data)
    finally:
        twin.client.close()
    return ts, refs, twin.walker.plans


def _fall(model: mujoco.MjModel, data: mujoco.MjData) -> str | None:
    """The fall criterion on the true state: why it fell, or None."""
    z = data.xpos[model.body("pelvis").id][2]
    tilt = math.acos(max(-1.0, min(1.0, data.xmat[model.body("torso").id][8])))
    if not np.all(np.isfinite(data.qpos)):
        return "state not finite"
    if z < FALL_HEIGHT:
        return f"pelvis at {z:.2f} m (< {FALL_HEIGHT} m)"
    if tilt > FALL_TILT:
        return f"trunk tilted {math.degrees(tilt):.1f} deg (> {math.degrees(FALL_TILT):.0f})"
    return None


def run_mujoco(scenario: Scenario, progress: Callable[[float], None] | None = None,
               stabilizer_on: bool = True, shadows: bool = True, compliance_on: bool = True,
               params: WholeBodyParams = WholeBodyParams(), planner_mode: Mode = "lockstep",
               fault_at: float | None = None, strategy: Strategy = "full"
               ) -> tuple[RunResult, WholeBodyTrace]:
    """Run a scenario on the whole-body robot.

    ``strategy``: the paper's ("full") or an ablation (:mod:`sim.strategy`).
    ``stabilizer_on`` / ``compliance_on`` False switch off (36)-(37) or the ankle
    damping control, for diagnosis. ``planner_mode``: see
    :mod:`sim.planner_process`; ``fault_at`` kills the planner process at that
    simulated time (fault injection: the run must go on).
    """
    wall0 = time.perf_counter()
    scenario, model_zmp = apply_strategy(scenario, strategy)
    model = load_model()
    data = home_data(model)
    mujoco.mj_forward(model, data)
    ctl = Controller(model, data, scenario, params, planner_mode, stabilizer_on,
                     compliance_on, model_zmp)
    walker, omega = ctl.walker, ctl.omega
    dt_c = CONTROL_EVERY * model.opt.timestep
    n = int(round(scenario.duration / dt_c))
    pushes = scenario.push
    push_bodies = [model.body(p.body).id for p in pushes]
    pending = list(range(len(pushes))) if shadows else []
    shadow_runs: dict[int, tuple] = {}
    rec = {k: np.full((n, 2), np.nan) for k in ("p_ref", "p_mod", "virt", "dx", "xi_act",
                                                "xi_des", "delta", "p_meas", "tilt", "est",
                                                "des")}
    rec3 = {k: np.zeros((n, 3)) for k in ("force", "com", "com_ik")}
    feet_rec = np.zeros((n, 2, 2))
    fell, fall_time, fall_reason, last = False, None, None, n
    poses: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = []
    drift: list[float] = []
    soles = {LEFT: model.site("left_sole_site").id, RIGHT: model.site("right_sole_site").id}
    wall_start = time.perf_counter()
    try:
        for k in range(n):
            t = k * dt_c
            if fault_at is not None and t >= fault_at and ctl.client.process is not None:
                ctl.client.process.kill()
                fault_at = None
            if planner_mode == "realtime":  # pace the simulation to the wall clock
                time.sleep(max(0.0, t - (time.perf_counter() - wall_start)))
            while pending and pushes[pending[0]].t <= t + 1e-9:  # fork before the push acts
                i = pending.pop(0)
                shadow_runs[i] = _shadow(ctl, model, data, t, 2.0 * ctl.timing.step_time, dt_c)
            steps_before = walker.steps_taken
            out = ctl.step(t, data, dt_c)
            if walker.steps_taken > steps_before:  # true touch-down vs the planned foothold
                side = ctl.timing.swing(walker.steps_taken - 1)
                planned = walker.plan.landing(walker.steps_taken - 1) or walker.feet[side]
                drift.append(float(np.linalg.norm(data.site_xpos[soles[side]][:2] -
                                                  planned.xy)))
            # record (the true state for the log and the verdict only)
            mujoco.mj_subtreeVel(model, data)
            com = data.subtree_com[1].copy()
            r = out["readings"]
            for key in ("p_ref", "p_mod", "virt", "dx"):
                rec[key][k] = out[key]
            rec["xi_act"][k] = com[:2] + data.subtree_linvel[1][:2] / omega
            rec["xi_des"][k] = walker.des.dcm(omega)
            rec["delta"][k] = walker.plan.delta
            rec["p_meas"][k], rec["tilt"][k] = r.zmp, (r.roll, r.pitch)
            rec["est"][k], rec["des"][k] = out["x_est"], walker.des.x
            rec3["force"][k] = np.sum([p.force(t) for p in pushes], axis=0) if pushes else 0.0
            rec3["com"][k], rec3["com_ik"][k] = com, ctl.ik.com_position()
            feet_rec[k] = [walker.feet[LEFT].xy, walker.feet[RIGHT].xy]
            if k % POSE_EVERY == 0:
                poses.append((t, data.xpos.copy(), data.xquat.copy(), data.xipos.copy()))
            fall_reason = _fall(model, data)
            if fall_reason is not None:
                fell, fall_time, last = True, t, k + 1
                break
            for _ in range(CONTROL_EVERY):
                data.xfrc_applied[:] = 0.0
                for p, b in zip(pushes, push_bodies, strict=True):
                    data.xfrc_applied[b, :3] += p.force(data.time)
                mujoco.mj_step(model, data)
            if progress is not None and k % 50 == 0:
                progress(t)
    finally:
        ctl.client.close()
    sl = slice(0, last)
    trace = Trace(np.arange(last) * dt_c, rec3["force"][sl],
                  *(rec[key][sl] for key in ("p_ref", "p_mod", "virt", "dx", "xi_act", "xi_des")),
                  feet_rec[sl], rec["delta"][sl], walker.replans, walker.plans, shadow_runs)
    extra = WholeBodyTrace(
        rec["p_meas"][sl], rec3["com"][sl], rec["tilt"][sl], rec["des"][sl], rec3["com_ik"][sl],
        rec["est"][sl], np.array(ctl.tick_ms), np.array(ctl.landing_error), np.array(drift),
        (np.array([p[0] for p in poses]), *(np.array([p[i] for p in poses]) for i in (1, 2, 3))),
        ctl.client.faults, ctl.client.restarts, 1e3 * np.array(ctl.client.latencies))
    result = RunResult(trace, fell, fall_time, fall_reason, walker.steps_taken,
                       time.perf_counter() - wall0, ctl.client.solver_name,
                       float(np.sum(model.body_mass)))
    return result, extra
