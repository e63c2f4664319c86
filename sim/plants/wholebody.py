"""The whole-body plant: MuJoCo at 1 kHz, the controller at 500 Hz, re-plans every 10 ms.

Per control tick, :class:`pushsim.sim.robot.controller.Controller` (sensors -> estimator
-> stabilizer -> swing + IK) sets the joint targets, then MuJoCo takes two physics
steps with the pushes applied at their bodies' CoMs. The true state is read only
for the records and the verdicts. Fall criterion (:func:`_fall`): pelvis below 0.5 m
or trunk tilted more than 45 degrees.

Each push gets an unpushed shadow (:func:`_shadow`), which its response is read against;
in lockstep on a machine with a second core it runs beside the run, in a forked copy of
the process (:class:`ShadowJob`), to the same bits. Realtime (:func:`_wait_until`) paces
the loop to the wall clock, spinning between ticks.
"""

from __future__ import annotations

import copy
import math
import os
import pickle
import signal
import sys
import time
import traceback
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from pushsim.planner.gait import LEFT, RIGHT
from pushsim.sim.config.controller import WholeBodyParams, as_dict
from pushsim.sim.config.scenario import Scenario
from pushsim.sim.config.strategy import Strategy, params_for, upper_body
from pushsim.sim.config.strategy import apply as apply_strategy
from pushsim.sim.planning.planner_process import Mode, PlannerClient
from pushsim.sim.planning.runlog import PlanLog, ReplanLog
from pushsim.sim.plants.health import Health, HealthRecorder, empty
from pushsim.sim.plants.plant import RunResult, Trace
from pushsim.sim.plants.pushes import PushClock
from pushsim.sim.plants.spool import Spool
from pushsim.sim.robot.controller import Controller
from pushsim.sim.robot.model import home_data
from pushsim.sim.robot.realism import plant_model
from pushsim.stabilizer.hip import HipParams

CONTROL_EVERY = 2  # physics steps per control tick (1 kHz / 500 Hz)
QPOS_EVERY = 4  # control ticks between recorded configurations (125 Hz: the video's
#                 0.25x slow motion at 30 fps needs 120 Hz; the Rerun log's body poses
#                 are these configurations' forward kinematics)
CHORE_ROOM = 0.0005  # [s] realtime: the least time left before a tick for a chore (_wait_until)
FALL_HEIGHT = 0.5  # [m] pelvis height below which the robot has fallen
FALL_TILT = math.radians(45.0)  # trunk tilt beyond which it has fallen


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
    planner_faults: int = 0  # planner process deaths or stalls (each followed by a restart)
    planner_restarts: int = 0
    latency_ms: np.ndarray = np.zeros(0)  # realtime mode: request -> plan applied [ms]
    qpos: tuple = (np.zeros(0), np.zeros((0, 0)))  # (t, qpos) at 125 Hz: the video, run.rrd
    planner_mode: str = "lockstep"
    health: Health = empty()  # what the fall analysis reads (pushsim.sim.plants.health)
    planner_wait: float = 0.0  # [s] the controller sent requests and waited for plans
    trunk: np.ndarray = np.zeros((0, 2))  # (N, 2) the hip strategy's trunk turn (roll, pitch)
    # [rad] (pushsim.stabilizer.hip); empty without it
    behind_ms: np.ndarray = np.zeros(0)  # (N,) realtime mode: how far each tick started after
    # its due time on the wall clock [ms] (0 when on time); empty in the other modes
    paced: tuple[float, float] | None = None  # realtime: (simulated, wall) seconds of the
    # paced loop, from the first tick's end (the planner process's first plan) to the last's


def copy_run(ctl: Controller, model: mujoco.MjModel, data: mujoco.MjData
             ) -> tuple[Controller, mujoco.MjData]:
    """A copy of the run as it is now: the controller, the simulation and the planner.

    In lockstep the planner process is forked (:meth:`PlannerClient.fork`), so the copy
    plans bit for bit as the run would; otherwise it gets a fresh in-process planner,
    which differs from the run's by solver tolerance (millimetres). The copy's records
    start empty.
    """
    client, planner = ctl.client, ctl.walker.planner
    # a process and a pipe do not copy: the copy's references to them are None, until set;
    # the records start empty (a long run's are not copied for each push)
    w = ctl.walker
    twin = copy.deepcopy(ctl, {id(client): None, id(planner): None, id(w.replans): ReplanLog(),
                               id(w.plans): PlanLog(), id(ctl.landing_error): []})
    if client.mode == "lockstep":  # an exact copy of the planner process, request in flight
        twin.client = client.fork()
    else:
        twin.client = PlannerClient(twin.timing, twin.walker.options, "inprocess")
        if ctl.walker.pending_request is not None and twin.walker.awaiting_plan:
            twin.client.submit(ctl.walker.pending_request)  # the plan the run waits for
    twin.walker.attach(twin.client, pipelined=ctl.walker.pipelined)
    twin_data = mujoco.MjData(model)
    mujoco.mj_copyData(twin_data, model, data)
    return twin, twin_data


def physics(model: mujoco.MjModel, data: mujoco.MjData, pushes, bodies: list[int]) -> None:
    """The physics steps of one control tick, each push's force at its body's CoM."""
    for _ in range(CONTROL_EVERY):
        data.xfrc_applied[:] = 0.0
        for p, b in zip(pushes, bodies, strict=True):
            data.xfrc_applied[b, :3] += p.force(data.time)
        mujoco.mj_step(model, data)


def _shadow(ctl: Controller, model: mujoco.MjModel, data: mujoco.MjData, t0: float,
            duration: float, dt: float) -> tuple[np.ndarray, np.ndarray, Sequence]:
    """The whole robot's unperturbed continuation from t0: (t, p_ref, plans).

    The simulation and the controller are copied as they are at the push's start
    and run on without the push; in lockstep the planner process is forked too
    (:meth:`pushsim.sim.planning.planner_process.PlannerClient.fork`), so until the push acts the
    copy is the run, bit for bit. Unlike the two-LIP model's shadow, the robot's own everyday model
    errors (its small virtual ZMP) go on in it as in the run, so a push's response
    is what the push changed, not what walking does anyway.
    """
    twin, shadow_data = copy_run(ctl, model, data)
    return _continue(twin, model, shadow_data, t0, duration, dt)


def _continue(twin: Controller, model: mujoco.MjModel, shadow_data: mujoco.MjData, t0: float,
              duration: float, dt: float) -> tuple[np.ndarray, np.ndarray, Sequence]:
    """Run a copy of the run (:func:`copy_run`) on from t0 without the pushes (_shadow)."""
    n = int(round(duration / dt))
    ts = t0 + dt * np.arange(n)
    refs = np.zeros((n, 2))
    try:
        for k, t in enumerate(ts):
            refs[k] = twin.step(float(t), shadow_data, dt).p_ref
            if _fall(model, shadow_data) is not None:
                return ts[:k + 1], refs[:k + 1], twin.walker.plans
            physics(model, shadow_data, (), [])
    finally:
        twin.client.close()
    return ts, refs, twin.walker.plans


def parallel_shadows(planner_mode: Mode) -> bool:
    """Whether a run's shadows run beside it, each in a process of its own (ShadowJob).

    In lockstep, where a copy of the run is exact (its planner process forked too), on
    Linux (``fork`` of a process with threads is unsafe on macOS) with a core to spare.
    Realtime keeps them in its own process, outside its clock: a shadow beside the paced
    loop would take the core it runs on.
    """
    return planner_mode == "lockstep" and sys.platform.startswith("linux") and \
        len(os.sched_getaffinity(0)) >= 2


class ShadowJob:
    """A push's shadow (:func:`_shadow`) computed in a forked copy of this process.

    The copy of the run (:func:`copy_run`, its planner process forked in lockstep) is
    made here at the push's start, then this process forks: the child runs it on, the
    same code on the same state, so its result is the sequential shadow's to the bit,
    and sends it back pickled; this process goes on with the run meanwhile. The child
    touches nothing but the copy (its own planner pipe, its own MuJoCo data) and leaves
    with ``os._exit``, so no handler of the run's (its records' files) runs twice.
    :meth:`result` waits for it. Why: paper_fig7's nine shadows cost about a third of
    the run's time in turn (the lab notebook).
    """

    def __init__(self, ctl: Controller, model: mujoco.MjModel, data: mujoco.MjData, t0: float,
                 duration: float, dt: float):
        twin, twin_data = copy_run(ctl, model, data)
        read, write = os.pipe()
        with warnings.catch_warnings():  # Python >= 3.12 warns of forking with threads
            warnings.simplefilter("ignore", DeprecationWarning)  # (the child uses none)
            pid = os.fork()
        if pid == 0:  # the child: never returns
            code = 0
            try:
                os.close(read)
                try:
                    payload = pickle.dumps(("ok", _continue(twin, model, twin_data, t0,
                                                            duration, dt)))
                except BaseException:
                    payload = pickle.dumps(("error", traceback.format_exc()))
                with os.fdopen(write, "wb") as out:
                    out.write(payload)
            except BaseException:
                code = 1
            finally:
                os._exit(code)
        os.close(write)
        twin.client.drop_pipe()  # the twin's planner pipe is the child's now
        self.pid, self._read = pid, read

    def result(self) -> tuple[np.ndarray, np.ndarray, Sequence]:
        """The shadow's (t, p_ref, plans), once the child has sent them.

        Raises:
            RuntimeError: The shadow failed in the child (its traceback in the message).
        """
        with os.fdopen(self._read, "rb") as f:
            payload = f.read()
        _pid, status = os.waitpid(self.pid, 0)
        if not payload:
            raise RuntimeError(f"a push's shadow run ended with no result (status {status})")
        kind, out = pickle.loads(payload)
        if kind != "ok":
            raise RuntimeError(f"a push's shadow run failed:\n{out}")
        return out

    def cancel(self) -> None:
        """Stop the child (the run failed: its shadows are not needed)."""
        try:
            os.kill(self.pid, signal.SIGKILL)
            os.waitpid(self.pid, 0)
        except (ProcessLookupError, ChildProcessError):
            pass
        os.close(self._read)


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


def _wait_until(due: float, chore: Callable[[], bool] | None = None) -> None:
    """Realtime: wait for the wall clock's ``due`` [s, perf_counter] on the core, spinning.

    A loop that sleeps between ticks runs each tick slower: on a 2-core virtual machine,
    realtime runs of walk_forward that slept had a control tick 1.4-1.9 times a lockstep
    run's and 5-59 % of their ticks late; spinning, about a lockstep run's tick and under
    0.1 % late (the lab notebook). A real-time control loop keeps its core; the planner
    process has the other.

    ``chore``: work that can be done ahead, a piece a call (False: none left), done
    while at least ``CHORE_ROOM`` is left.
    """
    while (now := time.perf_counter()) < due:
        if chore is not None and due - now > CHORE_ROOM and not chore():
            chore = None


def run_mujoco(scenario: Scenario, progress: Callable[[float], None] | None = None,
               stabilizer_on: bool = True, shadows: bool = True, compliance_on: bool = True,
               params: WholeBodyParams | None = None, planner_mode: Mode = "lockstep",
               fault_at: float | None = None, strategy: Strategy = "full",
               spool: Path | None = None) -> RunResult:
    """Run a scenario on the whole-body robot.

    ``strategy``: the paper's ("full") or an ablation (:mod:`pushsim.sim.config.strategy`).
    ``stabilizer_on`` / ``compliance_on`` False switch off (36)-(37) or the ankle
    damping control, for diagnosis. ``planner_mode``: see
    :mod:`pushsim.sim.planning.planner_process`; ``fault_at`` kills the planner process at that
    simulated time (fault injection: the run must go on). ``spool``: a folder for the
    per-tick records (:mod:`pushsim.sim.plants.spool`: memory that does not grow with the
    run's length); None keeps them in memory.

    Returns:
        The result, its ``wholebody`` the robot's own records (:class:`WholeBodyTrace`).
    """
    wall0 = time.perf_counter()
    scenario, model_zmp = apply_strategy(scenario, strategy)
    if params is None:  # the defaults with the scenario's [controller] entries
        params = params_for(scenario.controller, strategy)
    elif upper_body(strategy) and params.hip is None:
        params = params._replace(hip=HipParams())
    model = plant_model(scenario)  # the payload and the floor's friction, unknown to the controller
    data = home_data(model)
    mujoco.mj_forward(model, data)
    ctl = Controller(model, data, scenario, params, planner_mode, stabilizer_on,
                     compliance_on, model_zmp)
    walker, omega = ctl.walker, ctl.omega
    dt_c = CONTROL_EVERY * model.opt.timestep
    n = int(round(scenario.duration / dt_c))
    clock = PushClock(scenario.push, scenario.gait)
    pushes = clock.pushes  # a robot-clock push's start set when its phase begins
    push_bodies = [model.body(p.body).id for p in pushes]
    pending = list(range(len(pushes))) if shadows else []
    shadow_runs: dict[int, tuple] = {}
    jobs: dict[int, ShadowJob] = {}  # shadows beside the run (parallel_shadows)
    beside = parallel_shadows(planner_mode)
    records = Spool(spool)
    rec = {k: records.array((n, 2)) for k in ("p_ref", "p_mod", "virt", "dx", "xi_act",
                                              "xi_des", "delta", "p_meas", "tilt", "est",
                                              "des")}
    rec3 = {k: records.array((n, 3), 0.0) for k in ("force", "com", "com_ik")}
    trunk = records.array((n, 2), 0.0) if ctl.hip is not None else None
    feet_rec = records.array((n, 2, 2), 0.0)
    tick_ms = records.array((n,))
    behind_ms = np.zeros(n if planner_mode == "realtime" else 0)  # realtime: tick lateness
    fell, fall_time, fall_reason, last = False, None, None, n
    poses = Spool(spool)  # the configurations, in blocks of their own rows
    configs = poses.array((n // QPOS_EVERY + 1, model.nq), 0.0)
    drift: list[float] = []
    soles = {LEFT: model.site("left_sole_site").id, RIGHT: model.site("right_sole_site").id}
    health = HealthRecorder(model, n, records)
    wall_start = time.perf_counter()
    try:
        for k in range(n):
            t = k * dt_c
            records.advance(k)
            if fault_at is not None and t >= fault_at and ctl.client.process is not None:
                ctl.client.process.kill()
                fault_at = None
            if planner_mode == "realtime":  # pace the simulation to the wall clock
                behind = time.perf_counter() - wall_start - t
                if behind < 0.0:  # the records' next block set meanwhile (Spool.prepare)
                    _wait_until(wall_start + t, lambda: records.prepare(k) or
                                poses.prepare(k // QPOS_EVERY))
                else:  # started after its due time: how late (summary.json control_tick_ms)
                    behind_ms[k] = 1e3 * behind
            for i in clock.due(pending, t):  # fork before the push acts
                pending.remove(i)
                if beside:
                    jobs[i] = ShadowJob(ctl, model, data, t, 2.0 * ctl.timing.step_time, dt_c)
                    continue
                shadow0 = time.perf_counter()
                shadow_runs[i] = _shadow(ctl, model, data, t, 2.0 * ctl.timing.step_time, dt_c)
                # a shadow is the response's bookkeeping, not control: realtime pacing
                # stops its clock meanwhile
                wall_start += time.perf_counter() - shadow0
            steps_before = walker.steps_taken
            out = ctl.step(t, data, dt_c)
            clock.tick(t, walker.phase, t + dt_c)
            tick_ms[k] = ctl.tick_ms
            if k == 0:  # the first tick started the planner process and waited for its first
                wall_start = time.perf_counter() - dt_c  # plan: the wall clock starts now
            if walker.steps_taken > steps_before:  # true touch-down vs the planned foothold
                side = ctl.timing.swing(walker.steps_taken - 1)
                planned = walker.in_force.landing(walker.steps_taken - 1) or walker.feet[side]
                drift.append(float(np.linalg.norm(data.site_xpos[soles[side]][:2] -
                                                  planned.xy)))
            # record (the true state for the log and the verdict only)
            mujoco.mj_subtreeVel(model, data)
            com = data.subtree_com[1].copy()
            r = out.readings
            rec["p_ref"][k], rec["p_mod"][k] = out.p_ref, out.p_mod
            rec["virt"][k], rec["dx"][k] = out.virt, out.dx
            rec["xi_act"][k] = com[:2] + data.subtree_linvel[1][:2] / omega
            rec["xi_des"][k] = walker.des.dcm(omega)
            rec["delta"][k] = walker.in_force.delta
            rec["p_meas"][k], rec["tilt"][k] = r.zmp, (r.roll, r.pitch)
            rec["est"][k], rec["des"][k] = out.x_est, walker.des.x
            if trunk is not None and out.trunk is not None:
                trunk[k] = out.trunk
            rec3["force"][k] = np.sum([p.force(t) for p in pushes], axis=0) if pushes else 0.0
            rec3["com"][k], rec3["com_ik"][k] = com, ctl.ik.com_position()
            feet_rec[k] = [walker.feet[LEFT].xy, walker.feet[RIGHT].xy]
            health.record(k, t, dt_c, data, ctl, r, rec["xi_act"][k])
            if k % QPOS_EVERY == 0:
                poses.advance(k // QPOS_EVERY)
                configs[k // QPOS_EVERY] = data.qpos
            fall_reason = _fall(model, data)
            if fall_reason is not None:
                fell, fall_time, last = True, t, k + 1
                break
            physics(model, data, pushes, push_bodies)
            if progress is not None and k % 50 == 0:
                progress(t)
        wall_end = time.perf_counter()  # the paced loop's end (closing the planner: 0.1 s)
        while jobs:  # in push order, as the sequential shadows are
            i = next(iter(jobs))
            shadow_runs[i] = jobs.pop(i).result()
    finally:
        ctl.client.close()
        for job in jobs.values():
            job.cancel()
    paced = ((last - 1) * dt_c, wall_end - wall_start) if len(behind_ms) else None
    sl = slice(0, last)
    trace = Trace(t=np.arange(last) * dt_c, force=rec3["force"][sl], p_ref=rec["p_ref"][sl],
                  p_mod=rec["p_mod"][sl], virt=rec["virt"][sl], dx=rec["dx"][sl],
                  xi_act=rec["xi_act"][sl], xi_des=rec["xi_des"][sl], feet=feet_rec[sl],
                  delta=rec["delta"][sl], replans=walker.replans, plans=walker.plans,
                  shadows=shadow_runs)
    extra = WholeBodyTrace(
        p_meas=rec["p_meas"][sl], com=rec3["com"][sl], tilt=rec["tilt"][sl],
        com_des=rec["des"][sl], com_ik=rec3["com_ik"][sl], com_est=rec["est"][sl],
        tick_ms=tick_ms[sl], landing_error=np.array(ctl.landing_error),
        landing_drift=np.array(drift), planner_faults=ctl.client.faults,
        planner_restarts=ctl.client.restarts,
        latency_ms=1e3 * np.array(ctl.client.latencies),
        qpos=(np.arange(0, last, QPOS_EVERY) * dt_c,
              configs[:(last + QPOS_EVERY - 1) // QPOS_EVERY]),
        planner_mode=planner_mode, health=health.result(trace.t),
        planner_wait=ctl.client.wait,
        trunk=np.zeros((0, 2)) if trunk is None else trunk[sl],
        behind_ms=behind_ms[:last] if len(behind_ms) else np.zeros(0), paced=paced)
    return RunResult(trace=trace, fell=fell, fall_time=fall_time, fall_reason=fall_reason,
                     steps_taken=walker.steps_taken, wall_time=time.perf_counter() - wall0,
                     solver=ctl.client.solver_name, mass=float(np.sum(model.body_mass)),
                     wholebody=extra, timing=ctl.timing, controller=as_dict(params),
                     pushes=clock.applied())
