"""Probes of a push-recovery map: one push from a snapshot of the run, until it is decided.

A snapshot is the run (no pushes) stopped just before a cell's push time: on the
two-LIP model the walker and the actual LIP, on the whole-body robot the controller,
the simulation and the lockstep planner process. Each probe starts from a copy of it
(:meth:`pushsim.sim.robot.walker.Walker.fork`, :func:`pushsim.sim.plants.wholebody.copy_run`), so a
phase's snapshot is made once and serves every probe of that phase; copies are exact
and deterministic, so a probe's verdict does not depend on what ran before it.

A probe stops as soon as it is decided:

* it **fell** (the plant's own fall criterion; on the LIP also as soon as its DCM has
  left the capture region, from which it cannot be brought back), or
* it **settled**: from ``SETTLE_STEPS`` steps after the push ended (on the two-LIP
  model, ``LIP_SETTLE_STEPS``), for the last ``SETTLE_WINDOW`` seconds the virtual
  ZMP stayed below ``SETTLE_VIRT`` (the desired model no longer absorbs anything the
  feet cannot do) and the true DCM stayed within ``SETTLE_XI`` of the desired model's
  (the robot tracks its plan again; walking unpushed its error is at most 1.7 cm on
  the spot and 2.6 cm at 0.3 m/s); on the LIP its re-plans solved too, or
* it reached ``AFTER`` seconds after the push: then it survived if it did not fall.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np

from pushsim.sim.config.scenario import Model, Push, Scenario
from pushsim.sim.config.strategy import Strategy

PUSH_DURATION = 0.05  # [s] the maps' half-sine pushes
PUSH_BODY = "torso"  # the maps' pushes act at its CoM, 0.29 m above the robot's (on the back)
AFTER = 4.0  # [s] the longest a probe runs after its push
SETTLE_STEPS = 2
# The two-LIP model has no model error: once its virtual ZMP is back to zero, its DCM on the
# desired model's and its plans solved, it walks a feasible plan, so it has settled as soon
# as the window after the push shows it (checked against full runs: the same verdicts at
# and 0.3 N*s around each threshold of an 8-direction map).
LIP_SETTLE_STEPS = 0
# ... and on the LIP a probe has fallen as soon as its DCM leaves the capture region of the
# gait from now (pushsim.planner.limits.capture_region, with every landing free to change
# in the planner's region): no ZMP and no step can bring it back, and it diverges past the
# fall criterion within the probe (1 mm outside grows to 0.5 m in 1.9 s). Checked every
# CAPTURE_CHECK [s] from the push's end (3.8 ms a check), CAPTURE_MARGIN [m] beyond it.
# The capture region is the fixed clock's: with step timing on (strategy "timing") a
# re-timed step captures DCMs outside it, so those probes are not decided early.
CAPTURE_CHECK = 0.1
CAPTURE_MARGIN = 0.002
SETTLE_WINDOW = 0.25  # [s]
SETTLE_VIRT = 0.002  # [m]
SETTLE_XI = 0.04  # [m]


class _Settle:
    """The settled test of the module docstring over a sliding window."""

    def __init__(self, t_from: float, dt: float):
        self.t_from = t_from
        self.window: deque[bool] = deque(maxlen=max(1, int(round(SETTLE_WINDOW / dt))))

    def update(self, t: float, virt: np.ndarray, xi_err: np.ndarray) -> bool:
        self.window.append(bool(np.linalg.norm(virt) <= SETTLE_VIRT and
                                np.linalg.norm(xi_err) <= SETTLE_XI))
        return t >= self.t_from and len(self.window) == self.window.maxlen and \
            all(self.window)


# The robot's settings the two-LIP model can take instead of its own (LipSnapshot's
# ``like``; ``pushsim map --lip-like``): the soles' margins, the plans' delay, and the legs'
# angular momentum (pushsim.sim.plants.lip.LegMomentum)
LIP_LIKE = ("margins", "delay", "legs")


class LipSnapshot:
    """The two-LIP model walking the scenario, stopped at ``t_push`` (no pushes)."""

    def __init__(self, scenario: Scenario, strategy: Strategy, t_push: float,
                 at_body: bool = False, like: tuple[str, ...] = (),
                 record: tuple[float, ...] = ()):
        from pushsim.sim.config.gait import options_of, timing_of
        from pushsim.sim.config.strategy import apply
        from pushsim.sim.plants.lip import DT, LegMomentum, LipParams
        from pushsim.sim.robot.walker import Walker
        from pushsim.stabilizer.laws import Gains, LipState, lip_step, stabilize

        self._lip_step = lip_step  # imported here as the rest, called every tick by _step
        scenario, model_zmp = apply(scenario, strategy)
        self.params = LipParams(at_body=at_body)  # pushed at the point mass or at the
        # pushed body's height (pushsim.sim.plants.lip)
        omega = self.params.omega
        self.timing = timing_of(scenario)
        # ``like`` (LIP_LIKE): "margins", the robot's soles (WholeBodyParams): planned 3 cm
        # inside (5 mm as the fallback), the modified ZMP saturated 5 mm inside, else the
        # full soles; "delay", each plan applied one re-plan period after it was asked for,
        # as the robot's planner process's (pushsim.sim.robot.walker), else at once; "legs", the
        # model carries the robot's leg momentum (pushsim.sim.plants.lip.LegMomentum)
        self.opts = options_of(scenario, omega)
        self.sole = self.opts.sole
        unknown = set(like) - set(LIP_LIKE)
        if unknown:
            raise ValueError(f"lip_like: {sorted(unknown)} not in {LIP_LIKE}")
        self.delay = "delay" in like
        if "margins" in like:
            from pushsim.sim.config.controller import params_of

            # the robot's margins, its scenario's [controller] entries included
            plan_sole, fallback, self.sole = params_of(scenario.controller, False).soles()
            self.opts = options_of(scenario, omega, sole=plan_sole, fallback_sole=fallback)
        self.legs = LegMomentum(self.params) if "legs" in like else None
        self.gains = Gains.from_poles(omega)
        walker = Walker(self.timing, self.opts, self.gains.alpha, model_zmp=model_zmp,
                        planner=self._pipelined() if self.delay else None)
        act = LipState(walker.des.x.copy(), np.zeros(2))
        self.k0 = int(round(t_push / DT))
        self.dt = DT
        # ``record``: earlier times [s] whose :meth:`state` is kept in ``recorded`` (one
        # walk for several pushes' bounds); each as a snapshot stopped there would see it
        at = {int(round(r / DT)): r for r in record}
        self.recorded: dict[float, tuple[np.ndarray, dict, float]] = {}
        for k in range(self.k0):
            if k in at:
                self.walker, self.act = walker, act
                self.recorded[at[k]] = self.state()
            t = k * DT
            p_ref = self._tick(walker, t, self.legs)
            des = walker.des
            out = stabilize(self.gains, des.x - act.x, des.v - act.v, p_ref, self.polygon(walker))
            act = self._step(walker, act, out, np.zeros(2), self.legs)
        self.walker, self.act = walker, act
        for r in record:  # a time at or past the stop is the stop's state
            if int(round(r / DT)) >= self.k0:
                self.recorded[r] = self.state()

    def _tick(self, walker, t: float, legs) -> np.ndarray:
        """The walker's tick (:meth:`pushsim.sim.robot.walker.Walker.tick`): the ZMP reference."""
        if legs is not None:
            legs.before_tick(walker)
        return walker.tick(t)

    def _shift(self, walker, act, legs) -> np.ndarray | float:
        """What the legs' momentum adds to the actual LIP's DCM for its fall checks.

        With ``legs``, the DCM shifted by the momentum
        (:meth:`pushsim.sim.plants.lip.LegMomentum.dcm_shift`): the point whose motion is the
        LIP's about a CMP offset by the momentum, which the legs give back as they stop.
        """
        return 0.0 if legs is None else legs.dcm_shift(walker, act.v)

    def _step(self, walker, act, out, push_accel: np.ndarray, legs):
        """Both LIPs over one tick, the actual one pushed by ``push_accel`` [m/s²]."""
        lip_step = self._lip_step
        if legs is None:
            act = lip_step(act, out.modified, self.dt, self.params.omega, push_accel)
            walker.advance(out.virt, self.dt)
            return act
        on_act, on_des = legs.accels(walker)
        before, v_des = act, walker.des.v.copy()
        act = lip_step(act, out.modified, self.dt, self.params.omega, push_accel + on_act)
        walker.advance(out.virt, self.dt, on_des)
        legs.a_act = (act.v - before.v) / self.dt
        legs.a_des = (walker.des.v - v_des) / self.dt
        return act

    def _pipelined(self):
        """An in-process pipelined planner (its plans applied a re-plan period late)."""
        from pushsim.sim.planning.planner_process import PlannerClient

        return PlannerClient(self.timing, self.opts, "inprocess")

    def _fork(self):
        """The snapshot's walker, forked to run on (with the pipelined planner if delayed).

        The fork's pipeline starts empty: the plan in flight at the fork (asked for before
        the push) is not applied, so for up to one period the plan of 10 ms before stays
        in force. The first plan to see the push is asked for and applied when it would
        have been without the fork.
        """
        w = self.walker.fork()
        if self.delay:
            w.planner = w._client = self._pipelined()
        return w

    def polygon(self, walker) -> np.ndarray:
        """The support polygon the stabilizer saturates the modified ZMP to, now."""
        from pushsim.planner.support import polygon

        return polygon(walker.support(), self.sole)

    def state(self) -> tuple[np.ndarray, dict, float]:
        """The desired model's DCM, the footholds and the heading [rad] at the push."""
        w = self.walker
        return w.des.dcm(w.omega), dict(w.feet), 0.5 * (w.feet[1].yaw + w.feet[-1].yaw)

    def probe(self, push: Push) -> bool:
        """Whether the LIP survives ``push`` from this snapshot."""
        from pushsim.planner.limits import capture_distance
        from pushsim.sim.plants.lip import lip_fall
        from pushsim.stabilizer.laws import stabilize

        w, act, dt = self._fork(), self.act, self.dt
        legs = None if self.legs is None else self.legs.copy()
        omega = self.params.omega
        check = push.start + push.duration
        settle = _Settle(push.start + push.duration + LIP_SETTLE_STEPS * self.timing.step_time, dt)
        for k in range(self.k0, self.k0 + int(round((AFTER + push.duration) / dt))):
            t = k * dt
            p_ref = self._tick(w, t, legs)
            des, poly = w.des, self.polygon(w)
            out = stabilize(self.gains, des.x - act.x, des.v - act.v, p_ref, poly)
            if lip_fall(act, poly, self.opts, self._shift(w, act, legs)) is not None:
                return False
            if t >= check and not self.opts.timing:  # decided early: no ZMP and no landing
                # on the fixed clock can capture it any more
                check = t + CAPTURE_CHECK
                if capture_distance(omega, self.timing, t, w.feet,
                                    act.dcm(omega) + self._shift(w, act, legs),
                                    self.sole, self.opts.max_reach,
                                    self.opts.min_lateral,
                                    self.opts.reach_center) > CAPTURE_MARGIN:
                    return False
            solved = bool(w.replans) and w.replans[-1].status == "solved"
            if settle.update(t, out.virt if solved else np.full(2, np.inf),
                             act.dcm(omega) - des.dcm(omega)):
                return True
            act = self._step(w, act, out, self.params.push_accel((push,), t), legs)
        return True

    def respond(self, push: Push) -> str:
        """The response class of ``push`` (:func:`pushsim.sim.outputs.summary.push_response`).

        Measured against the snapshot's unpushed shadow, the two-LIP model's as in
        ``run_lip`` (the controller driven with no virtual ZMP).
        """
        from pushsim.sim.plants.lip import lip_fall
        from pushsim.sim.robot.walker import shadow
        from pushsim.stabilizer.laws import stabilize

        t0, window = self.k0 * self.dt, 2.0 * self.timing.step_time
        if getattr(self, "_shadow", None) is None:
            self._shadow = shadow(self._fork(), t0, window, self.dt)
        w, act, dt = self._fork(), self.act, self.dt
        legs = None if self.legs is None else self.legs.copy()
        rec = []
        for k in range(self.k0, self.k0 + int(round(window / dt))):
            t = k * dt
            p_ref = self._tick(w, t, legs)
            des, poly = w.des, self.polygon(w)
            out = stabilize(self.gains, des.x - act.x, des.v - act.v, p_ref, poly)
            rec.append((t, p_ref, out.virt))
            if lip_fall(act, poly, self.opts, self._shift(w, act, legs)) is not None:
                break
            act = self._step(w, act, out, self.params.push_accel((push,), t), legs)
        return _classify(rec, w.plans, self._shadow, push, self.timing.step_time)

    def close(self) -> None:
        """Nothing to release."""


class RobotSnapshot:
    """The whole-body robot walking the scenario, stopped at ``t_push`` (no pushes)."""

    def __init__(self, scenario: Scenario, strategy: Strategy, t_push: float):
        import mujoco

        from pushsim.sim.config.strategy import apply, params_for
        from pushsim.sim.plants.wholebody import CONTROL_EVERY, physics
        from pushsim.sim.robot.controller import Controller
        from pushsim.sim.robot.model import home_data
        from pushsim.sim.robot.realism import plant_model

        scenario, model_zmp = apply(scenario, strategy)
        self.model = plant_model(scenario)
        self.data = home_data(self.model)
        mujoco.mj_forward(self.model, self.data)
        params = params_for(scenario.controller, strategy)
        self.ctl = Controller(self.model, self.data, scenario, params, "lockstep",
                              True, True, model_zmp)
        self.dt = CONTROL_EVERY * self.model.opt.timestep
        self.k0 = int(round(t_push / self.dt))
        for k in range(self.k0):
            self.ctl.step(k * self.dt, self.data, self.dt)
            physics(self.model, self.data, (), [])
        self.timing = self.ctl.timing

    def state(self) -> tuple[np.ndarray, dict, float]:
        """The desired model's DCM, the footholds and the heading [rad] at the push."""
        w = self.ctl.walker
        return w.des.dcm(w.omega), dict(w.feet), 0.5 * (w.feet[1].yaw + w.feet[-1].yaw)

    def probe(self, push: Push) -> bool:
        """Whether the robot survives ``push`` from this snapshot."""
        import mujoco

        from pushsim.sim.plants.wholebody import _fall, copy_run, physics

        model = self.model
        ctl, data = copy_run(self.ctl, model, self.data)
        body = [model.body(push.body).id]
        omega = ctl.omega
        settle = _Settle(push.start + push.duration + SETTLE_STEPS * self.timing.step_time, self.dt)
        try:
            for k in range(self.k0, self.k0 + int(round((AFTER + push.duration) / self.dt))):
                t = k * self.dt
                out = ctl.step(t, data, self.dt)
                if _fall(model, data) is not None:
                    return False
                mujoco.mj_subtreeVel(model, data)
                xi = data.subtree_com[1][:2] + data.subtree_linvel[1][:2] / omega
                if settle.update(t, out.virt, xi - ctl.walker.des.dcm(omega)):
                    return True
                physics(model, data, (push,), body)
            return True
        finally:
            ctl.client.close()

    def respond(self, push: Push) -> str:
        """The response class of ``push``.

        Measured against the snapshot's unpushed shadow: the whole run continued without
        the push, as the robot's runs measure responses.
        """
        from pushsim.sim.plants.wholebody import _fall, _shadow, copy_run, physics

        model, dt = self.model, self.dt
        t0, window = self.k0 * dt, 2.0 * self.timing.step_time
        if getattr(self, "_shadow", None) is None:
            self._shadow = _shadow(self.ctl, model, self.data, t0, window, dt)
        ctl, data = copy_run(self.ctl, model, self.data)
        body = [model.body(push.body).id]
        rec = []
        try:
            for k in range(self.k0, self.k0 + int(round(window / dt))):
                t = k * dt
                out = ctl.step(t, data, dt)
                rec.append((t, out.p_ref, out.virt))
                if _fall(model, data) is not None:
                    break
                physics(model, data, (push,), body)
        finally:
            ctl.client.close()
        return _classify(rec, ctl.walker.plans, self._shadow, push, self.timing.step_time)

    def close(self) -> None:
        """Stop the snapshot's planner process."""
        self.ctl.client.close()


def _classify(rec: list, plans: Sequence, shadow: tuple, push: Push, step_time: float) -> str:
    """push_response on the probe's own records."""
    from types import SimpleNamespace

    from pushsim.sim.outputs.summary import push_response

    trace = SimpleNamespace(t=np.array([r[0] for r in rec]),
                            p_ref=np.array([r[1] for r in rec]),
                            virt=np.array([r[2] for r in rec]), plans=plans,
                            shadows={0: shadow})
    return push_response(trace, 0, push, step_time)["response"]


def snapshot(model: Model, scenario: Scenario, strategy: Strategy, t_push: float,
             lip_at_body: bool = False, lip_like: tuple[str, ...] = ()):
    """A :class:`LipSnapshot` or a :class:`RobotSnapshot`.

    ``lip_at_body``: the LIP is pushed at the pushed body's height, not at its point mass.
    ``lip_like``: the robot's planner settings the LIP takes (:data:`LIP_LIKE`).
    """
    if model == "lip":
        return LipSnapshot(scenario, strategy, t_push, lip_at_body, lip_like)
    return RobotSnapshot(scenario, strategy, t_push)


def heading_direction(heading: float, angle_deg: float) -> tuple[float, float, float]:
    """World-frame unit vector ``angle_deg`` counter-clockwise from the heading."""
    a = heading + math.radians(angle_deg)
    return (math.cos(a), math.sin(a), 0.0)
