"""The desired side of the controller: gait clock, plan in force, feet, desired model.

Shared by the two-LIP model and the whole-body loop. Per control tick:
:meth:`Walker.tick` handles phase changes (a swing foot lands where the plan in
force puts it) and re-plans every 10 ms and at every phase change;
:meth:`Walker.advance` integrates the desired LIP with the plan's ZMP plus the
virtual ZMP (37). A re-plan the planner could not solve at all ("failed")
leaves the plan in force, and is counted.

:meth:`Walker.fork` copies it with a fresh planner: the two-LIP model's
"unperturbed" shadow a push's response is measured against (sim.outputs.summary). The
whole-body robot's shadow copies the whole run instead (pushsim.sim.plants.wholebody).
"""

from __future__ import annotations

import copy

import numpy as np

from pushsim.planner.gait import LEFT, RIGHT, Phase, Timing
from pushsim.planner.planner import Options, Plan, Planner, Request
from pushsim.planner.support import Foot, polygon
from pushsim.sim.planning.planner_process import PlannerClient
from pushsim.sim.planning.runlog import PlanLog, PlanRecord, Replan, ReplanLog
from pushsim.sim.robot.swing import Around, Swing
from pushsim.stabilizer.laws import LipState, lip_step

REPLAN_PERIOD = 0.01  # [s]
HALF_WIDTH = 0.09  # [m] feet at y = +-0.09 when standing


class Walker:
    """Planner + desired LIP + gait bookkeeping (no MuJoCo, no actual state)."""

    def __init__(self, timing: Timing, options: Options, virt_rate: float,
                 feet: tuple[Foot, Foot] = (Foot(0.0, HALF_WIDTH), Foot(0.0, -HALF_WIDTH)),
                 planner: Planner | PlannerClient | None = None, model_zmp: bool = True):
        self.timing, self.options, self.virt_rate = timing, options, virt_rate
        # False: the virtual ZMP does not reach the desired model, so the plan never
        # answers a push (the "stabilizer only" ablation, sim.strategy)
        self.model_zmp = model_zmp
        self.planner: Planner | PlannerClient = planner if planner is not None else \
            Planner(timing, options)
        self.feet = {LEFT: feet[0], RIGHT: feet[1]}
        mid = 0.5 * (feet[0].xy + feet[1].xy)
        self.des = LipState(mid.copy(), np.zeros(2))
        self.plan: Plan | None = None
        self.phase: Phase = timing.phase_at(0.0)
        self.virt = np.zeros(2)
        self.p_ref = mid.copy()
        self.steps_taken = 0
        # added to the desired model's DCM in each request: the whole-body loop's
        # angular momentum term (pushsim.stabilizer.laws.momentum_dcm_offset); 0 on the LIP
        self.dcm_offset = np.zeros(2)
        self.replans = ReplanLog()  # every re-plan
        self.plans = PlanLog()  # every accepted plan, when applied
        self._next_replan = 0.0
        # A planner with submit/collect (sim.planner_process, lockstep and in-process) is
        # pipelined: a plan asked for at t is applied from t + plan_delay (one re-plan
        # period), computed meanwhile in its process while the controller and the
        # physics run — the paper's two-process timing, and still deterministic.
        self.plan_delay = REPLAN_PERIOD
        self._client = planner if isinstance(planner, PlannerClient) and \
            planner.mode != "realtime" else None  # the pipelined planner, if any
        self._pending: float | None = None
        # realtime: the planner process's plans are applied the tick they arrive
        self._realtime = planner if isinstance(planner, PlannerClient) and \
            planner.mode == "realtime" else None
        self.pending_request: Request | None = None
        # the foot in the air (both plants): its horizontal quintic toward the plan's
        # landing, what bounds a late landing change (Request.swing_box)
        self.swing: Swing | None = None
        self.swing_step: int | None = None
        self.swing_out: tuple[np.ndarray, float] | None = None  # (x, y, yaw), height
        self._t = 0.0

    @property
    def in_force(self) -> Plan:
        """The plan in force (there is one from the first :meth:`tick` on)."""
        assert self.plan is not None, "no plan before the first tick"
        return self.plan

    @property
    def omega(self) -> float:
        """LIP natural frequency [1/s]."""
        return self.options.omega

    @property
    def pipelined(self) -> bool:
        """Whether plans come from a pipelined planner (asked at t, applied at t + delay)."""
        return self._client is not None

    @property
    def awaiting_plan(self) -> bool:
        """Whether a plan has been asked of the pipelined planner and not yet applied."""
        return self._pending is not None

    def attach(self, client: PlannerClient, pipelined: bool) -> None:
        """Plan with ``client`` from now on (a copy of the run gets its own planner)."""
        self.planner = client
        self._client = client if pipelined else None

    def fork(self) -> Walker:
        """A copy from this instant with a fresh planner and empty records."""
        w = Walker.__new__(Walker)
        w.__dict__.update(self.__dict__)
        w.planner = Planner(self.timing, self.options)
        w._client, w._pending, w._realtime = None, None, None
        w.feet = dict(self.feet)
        w.swing = copy.copy(self.swing)
        w.replans, w.plans = ReplanLog(), PlanLog()
        return w

    def tick(self, t: float) -> np.ndarray:
        """Phase bookkeeping and re-planning at time t; returns the ZMP reference now."""
        now = self.timing.phase_at(t)
        if now != self.phase:
            if self.phase.kind == "ss":  # touch-down where the plan in force says
                side = self.timing.swing(self.phase.step)
                landed = self.plan.landing(self.phase.step) if self.plan is not None else None
                self.feet[side] = landed if landed is not None else self.timing.landing(
                    self.phase.step, self.feet[-side])
                self.steps_taken += 1
            self.phase = now
        self._t = t
        if now.kind == "ss" and (self.swing is None or self.swing_step != now.step):
            foot = self.feet[self.timing.swing(now.step)]
            self.swing = Swing(np.array([foot.x, foot.y, foot.yaw]), now.t0, now.t1,
                               around=self._around(self.feet[now.stance]))
            self.swing_step = now.step
        client = self._client
        if self._pending is not None and client is not None and \
                t >= self._pending + self.plan_delay - 1e-9:
            self._accept(client.collect(), self._pending)
            self._pending = None
        if self._realtime is not None and self.plan is not None:
            arrived = self._realtime.arrived()
            if arrived is not None:
                self._accept(arrived, t)
        plan = self.plan
        due = plan is None or t >= self._next_replan - 1e-9 or plan.t0 < self.phase.t0
        if self._realtime is not None and self._realtime.in_flight:
            due = False  # realtime: one request at a time; its plan is applied on arrival
        if due and self._pending is None and self.planner.due(t):
            if plan is not None and client is not None:
                self.pending_request = self.request(t)
                client.submit(self.pending_request)
                self._pending = t
                self._next_replan = t + REPLAN_PERIOD
            else:
                self._replan(t)
        assert self.plan is not None
        self.p_ref = self.plan.zmp(t)
        return self.p_ref

    def request(self, t: float) -> Request:
        """What a re-plan at t sends: desired DCM, ZMP state of the plan in force, feet.

        On the robot ``dcm_offset`` (the angular momentum's, from the controller) is added
        to the DCM, and as a ZMP offset to the virtual ZMP, predicted to decay with it:
        the shifted DCM sees its CMP that far from the ZMP
        (:func:`pushsim.stabilizer.laws.momentum_dcm_offset`).
        """
        plan = self.plan
        p0 = plan.state(t) if plan is not None else np.array([self.p_ref, [0, 0], [0, 0]])
        swing = plan.landing(self.phase.step) if plan is not None and \
            self.phase.kind == "ss" else None
        goal, sw = self.swing_goal(), self.swing
        box = None if goal is None or sw is None else sw.reachable(t, goal.xy)
        state = None
        if goal is not None and sw is not None and self.options.timing:
            start = sw.move_window()[0]
            state = (sw.p[:2].copy(), sw.v[:2].copy(), sw.a[:2].copy(), sw.t0,
                     sw.params.move_start, sw.end_fraction(), start if t >= start else None,
                     *sw.phase(t))
        crossed = (plan.changed_step, plan.crossover) if plan is not None and \
            plan.crossover and plan.changed_step is not None else None
        return Request(t, self.des.dcm(self.omega) + self.dcm_offset, p0, self.feet[LEFT],
                       self.feet[RIGHT], swing, self.virt + self.dcm_offset, self.virt_rate,
                       box, self.timing if self.timing.retimes else None, state, crossed,
                       self.des.x.copy())

    def retime(self, t: float, single_support: float, next_double_support: float) -> None:
        """Re-time the step in force at t.

        Its single support and the next double support get these lengths [s]
        (:meth:`pushsim.planner.gait.Timing.retimed`).

        The walker's clock is the one source of truth: the phase in force gets its new
        end, a foot in the air is re-timed to land then (:meth:`Swing.retime`), and the
        planner plans on the new clock from the next request.

        Raises:
            ValueError: No step in force (standing), or the new lengths would end the
                phase in force before t.
        """
        ph = self.phase
        if ph.kind not in ("ds", "ss") or ph.stance == 0:
            raise ValueError(f"no step to re-time at {t} s ({ph.kind})")
        timing = self.timing.retimed(ph.step, single_support, next_double_support)
        if not self._adopt(timing, t):
            raise ValueError(f"re-timing step {ph.step} at {t} s would end its {ph.kind} "
                             f"before then")

    def _replan(self, t: float) -> None:
        self._next_replan = t + REPLAN_PERIOD
        self._accept(self.planner.plan(self.request(t)), t)

    def _accept(self, new: Plan | None, t: float) -> None:
        plan = self.plan
        if new is None:  # planner process: still computing (realtime) or a fault
            if plan is None:
                raise RuntimeError("the planner gave no first plan")
            return
        if new.timing is not None and new.timing != self.timing and \
                not self._adopt(new.timing, self._t):
            # re-timed for a phase that has passed meanwhile: the plan in force stays,
            # and the re-plan is counted as "late" (summary.json, planner.timing)
            self.replans.append(Replan(new.t0, "late", new.solve_ms, new.cycle_ms,
                                       new.iterations, new.candidates, new.capped))
            return
        self.replans.append(Replan(new.t0, new.status, new.solve_ms, new.cycle_ms,
                                   new.iterations, new.candidates, new.capped))
        if new.status != "failed" or plan is None:
            self.plan = new
            self.plans.append((t, PlanRecord.of(new, self.plans.last())))

    def _adopt(self, timing: Timing, t: float) -> bool:
        """Take a re-timed clock at t (the planner's, which its plan is made on, or retime's).

        False (nothing changed) if it would end the phase in force before t.
        """
        now = timing.phase_at(t)
        if (now.kind, now.step) != (self.phase.kind, self.phase.step):
            return False
        self.timing, self.phase = timing, now
        if now.kind == "ss" and self.swing is not None and self.swing_step == now.step:
            self.swing.retime(t, now.t1)
        self.planner.adopt(timing)
        return True

    def _around(self, stance: Foot) -> Around | None:
        """With crossover steps on, the keep-out box about the stance foot for the swing."""
        if not self.options.crossover:
            return None
        return Around(stance.x, stance.y, stance.yaw, *self.options.keep_out())

    def support(self) -> tuple[Foot, ...]:
        """The feet on the ground now."""
        if self.phase.kind == "ss":
            return (self.feet[self.phase.stance],)
        return (self.feet[LEFT], self.feet[RIGHT])

    def polygon(self) -> np.ndarray:
        """Support polygon now (CCW vertices)."""
        return polygon(self.support(), self.options.sole)

    def advance(self, virt: np.ndarray, dt: float,
                accel: np.ndarray | tuple[float, float] = (0.0, 0.0)) -> None:
        """Integrate the desired LIP over dt with ``p_ref + virt`` (37); move the swing.

        Without the model ZMP control (``model_zmp`` False) virt is taken as 0. ``accel``
        [m/s²] is a horizontal CoM acceleration the LIP does not have (the whole-body
        loop's centroidal angular momentum, pushsim.sim.robot.controller). The foot in the air
        follows its quintic toward the plan's landing (``swing_out``).
        """
        self.virt = np.asarray(virt, float) if self.model_zmp else np.zeros(2)
        self.des = lip_step(self.des, self.p_ref + self.virt, dt, self.omega, accel)
        goal = self.swing_goal()
        self.swing_out = None if goal is None or self.swing is None else \
            self.swing.step(self._t, np.array([goal.x, goal.y, goal.yaw]), dt)

    def swing_goal(self) -> Foot | None:
        """Where the foot in the air is headed: the plan's landing (None: no foot in the air)."""
        if self.phase.kind != "ss" or self.swing is None:
            return None
        landing = self.plan.landing(self.phase.step) if self.plan is not None else None
        return landing or self.feet[self.timing.swing(self.phase.step)]


def shadow(walker: Walker, t0: float, duration: float, dt: float
           ) -> tuple[np.ndarray, np.ndarray, PlanLog]:
    """Run a fork of ``walker`` unperturbed (virtual ZMP 0) from t0: (t, p_ref, plans)."""
    w = walker.fork()
    n = int(round(duration / dt))
    ts = t0 + dt * np.arange(n)
    refs = np.zeros((n, 2))
    for k, t in enumerate(ts):
        refs[k] = w.tick(float(t))
        w.advance(np.zeros(2), dt)
    return ts, refs, w.plans
