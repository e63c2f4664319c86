"""The paper's Fig. 5 error model: a desired LIP driven by the planner, an actual LIP pushed.

Per 1 ms tick: the ZMP reference ``p_ref`` of the plan in force; the
stabilizer (36) on ``Delta x = x_des - x_act``; the modified ZMP saturated to
the support polygon drives the actual LIP (85 kg, pushes as force / mass on
its CoM, or pushed at a body's height, below); ``p_ref + Delta p_virt`` (37) drives
the desired LIP. The planner
re-plans every 10 ms and at every phase change from the desired LIP's DCM,
the plan's ZMP state and the virtual ZMP (38). A swing foot lands where the
plan in force puts it.

Pushed at a body's height (``LipParams.at_body``): the push acts ``arm`` above the CoM
(``Push.body``'s CoM above the robot's, :func:`pushsim.sim.robot.model.body_arm`) on a body
that keeps its attitude, as the paper's controller keeps the robot's. The moment
balance about the ZMP, ``m g (x - p) - m h xdd + F (h + arm) = 0``, gives
``xdd = omega^2 (x - p) + F (h + arm) / (m h)``: the ground reacts the push's moment
about the CoM, and the CoM takes ``(h + arm) / h`` of the force's acceleration (1.33 on
the torso). A body that stores the moment as rotation for a while and gives it back
later ends with the same angular momentum about its support, ``P (h + arm)``: a
stopped robot has to cancel it either way, so this is what a push at that height asks
of any controller that ends upright (one that lets go of the moment later does better
by the DCM's discount, the hip strategy's gain).

Fall criterion: the actual LIP's DCM is further than the farthest landing
(``Options.farthest``: 0.4 m in the paper's step region) plus the sole's front (0.14 m)
from the support polygon: no step within the reach can
put a sole under it, and outside the polygon it only diverges. Checked every
tick; the run stops there with ``fell``.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numpy as np

from pushsim.planner.gait import LEFT, RIGHT
from pushsim.planner.planner import Options
from pushsim.planner.support import distance_outside
from pushsim.sim.config.gait import options_of, timing_of
from pushsim.sim.config.scenario import Scenario
from pushsim.sim.config.strategy import Strategy
from pushsim.sim.config.strategy import apply as apply_strategy
from pushsim.sim.plants.plant import RunResult, Trace
from pushsim.sim.plants.pushes import PushClock
from pushsim.sim.plants.spool import Spool
from pushsim.sim.robot.conventions import yaw_between
from pushsim.sim.robot.model import MASS
from pushsim.sim.robot.walker import Walker, shadow
from pushsim.stabilizer.laws import (
    Gains,
    LipState,
    lip_step,
    momentum_accel,
    momentum_dcm_offset,
    stabilize,
)

G = 9.81
DT = 0.001  # [s] physics tick


class LipParams(NamedTuple):
    """The LIP's physical parameters (the robot's: 85 kg, CoM height 0.871 m).

    ``at_body``: pushes act at their body's height, not at the point mass (module
    docstring).
    """

    mass: float = MASS
    height: float = 0.871
    at_body: bool = False

    def push_gain(self, body: str) -> float:
        """What a push on ``body`` gives the CoM per unit of its force.

        1 at the point mass, ``(h + arm) / h`` at the body's height (module docstring).
        """
        if not self.at_body:
            return 1.0
        from pushsim.sim.robot.model import body_arm

        return (self.height + body_arm(body)) / self.height

    def push_accel(self, pushes, t: float) -> np.ndarray:
        """The CoM's horizontal acceleration [m/s^2] the ``pushes`` give at ``t``."""
        if not pushes:
            return np.zeros(2)
        if len(pushes) == 1:  # a map's probe: no list to sum (the same bits)
            f = np.array(pushes[0].force(t)[:2])
            return (f * self.push_gain(pushes[0].body) if self.at_body else f) / self.mass
        f = np.sum([np.asarray(p.force(t)) * self.push_gain(p.body) if self.at_body
                    else p.force(t) for p in pushes], axis=0)
        return f[:2] / self.mass

    @property
    def omega(self) -> float:
        """sqrt(g / h) [1/s]."""
        return math.sqrt(G / self.height)


# The legs' centroidal angular momentum, measured on the whole-body IK in the middle of a
# single support walking at 0.3 m/s (walk_forward at 8.98 s, 2026-12-24), in the stance
# foot's heading frame, along it (L_y) and across it (L_x) [N·m·s per m/s]: per m/s of the
# swing foot's velocity, the stance foot, the CoM and the trunk held (a foot swinging forward
# below the CoM turns the body nose-down, L_y < 0), and per m/s of the CoM's, both feet and
# the trunk held (the legs then turn the other way about the CoM). Walking at 0.3 m/s the
# two cancel on average: the swing foot moves at 0.6 m/s on average, -5.03 * 0.6 + 10.1 *
# 0.3 = 0.0.
LEG_MOMENTUM_SWING = (-5.03, 4.47)
LEG_MOMENTUM_COM = (10.1, -9.36)


class LegMomentum:
    """The legs' angular momentum, paid by the two-LIP model (``--lip-like legs``).

    The two-LIP model's legs have no mass: a landing moved against the swing foot's
    motion costs it nothing, nor does the CoM's motion over the feet. With this, the
    model carries the robot's leg momentum, in the stance foot's heading frame
    ``L = k_swing v_swing + k_com v_com`` per axis (:data:`LEG_MOMENTUM_SWING`,
    :data:`LEG_MOMENTUM_COM`; ``v_swing`` the walker's :class:`pushsim.sim.robot.swing.Swing`,
    the quintic the robot's swing foot follows, zero with no foot in the air). Its rate
    drives both LIPs as the robot's does: :func:`pushsim.stabilizer.laws.momentum_accel`
    on the actual LIP (the ground pays it) and on the desired one (which knows it, as
    the robot's desired model knows the IK reference's), and
    :func:`pushsim.stabilizer.laws.momentum_dcm_offset` of the desired model's on the DCM
    the planner is given. The CoM's part of the rate is each LIP's acceleration of the
    tick before (explicit: ``k_com / (m z)`` is 0.14, so it converges), the swing's
    the swing foot's acceleration held over the tick.
    """

    def __init__(self, params: LipParams, swing: tuple[float, float] = LEG_MOMENTUM_SWING,
                 com: tuple[float, float] = LEG_MOMENTUM_COM):
        self.mass, self.height, self.omega = params.mass, params.height, params.omega
        self.k_swing, self.k_com = swing, com
        self.a_act = np.zeros(2)  # each LIP's CoM acceleration over the last tick, world
        self.a_des = np.zeros(2)

    def copy(self) -> LegMomentum:
        """A copy with its own accelerations (a probe's, from a snapshot's)."""
        out = copy.copy(self)
        out.a_act, out.a_des = self.a_act.copy(), self.a_des.copy()
        return out

    def _momentum(self, walker: Walker, swing: np.ndarray, com: np.ndarray) -> np.ndarray:
        """``L`` (or its rate) of a swing foot and CoM velocity (or acceleration), world x, y."""
        stance = walker.phase.stance
        yaw = walker.feet[stance].yaw if stance else yaw_between(walker.feet[LEFT].yaw,
                                                                 walker.feet[RIGHT].yaw)
        c, s = math.cos(yaw), math.sin(yaw)
        along = self.k_swing[0] * (c * swing[0] + s * swing[1]) + \
            self.k_com[0] * (c * com[0] + s * com[1])
        across = self.k_swing[1] * (-s * swing[0] + c * swing[1]) + \
            self.k_com[1] * (-s * com[0] + c * com[1])
        lx, ly = across, along  # L_x from motion across the heading, L_y along it
        return np.array([c * lx - s * ly, s * lx + c * ly])

    def _swing(self, walker: Walker, what: str) -> np.ndarray:
        if walker.phase.kind != "ss" or walker.swing is None:
            return np.zeros(2)
        return getattr(walker.swing, what)[:2]

    def momentum(self, walker: Walker, v_com: np.ndarray) -> np.ndarray:
        """The legs' angular momentum about the CoM, x and y [N·m·s], world."""
        return self._momentum(walker, self._swing(walker, "v"), v_com)

    def dcm_shift(self, walker: Walker, v_com: np.ndarray) -> np.ndarray:
        """What that momentum adds to a DCM [m] (:func:`momentum_dcm_offset`)."""
        return momentum_dcm_offset(self.momentum(walker, v_com), self.mass, self.height,
                                   self.omega)

    def before_tick(self, walker: Walker) -> None:
        """Give the planner's request the DCM shifted by the desired model's leg momentum."""
        walker.dcm_offset = self.dcm_shift(walker, walker.des.v)

    def accels(self, walker: Walker) -> tuple[np.ndarray, np.ndarray]:
        """The CoM accelerations [m/s²] the momentum's rate gives the actual and desired LIPs."""
        swing = self._swing(walker, "a")
        act, des = (momentum_accel(self._momentum(walker, swing, a), self.mass, self.height)
                    for a in (self.a_act, self.a_des))
        return act, des


def lip_fall(act: LipState, poly: np.ndarray, opts: Options,
             shift: np.ndarray | float = 0.0) -> str | None:
    """The fall criterion (module docstring) on the actual LIP: why it fell, or None.

    ``shift`` [m]: added to its DCM (the legs' momentum's, :meth:`LegMomentum.dcm_shift`).
    """
    if not np.all(np.isfinite(act.x)):
        return "state not finite"
    outside = distance_outside(act.dcm(opts.omega) + shift, poly)
    if outside > opts.farthest() + opts.sole.front:
        return (f"DCM {outside:.2f} m outside the support polygon (> max step "
                f"{opts.farthest():g} m + sole front {opts.sole.front:g} m): not capturable")
    return None


def run_lip(scenario: Scenario, params: LipParams = LipParams(),
            options: dict | None = None, pushes=None,
            progress: Callable[[float], None] | None = None, shadows: bool = True,
            strategy: Strategy = "full", spool: Path | None = None) -> RunResult:
    """Run a scenario on the two-LIP model; ``pushes`` overrides the scenario's.

    With ``shadows``, each push also gets an unperturbed continuation from its
    start (:func:`pushsim.sim.robot.walker.shadow`) for its response classification.
    ``strategy``: the paper's ("full") or an ablation (:mod:`pushsim.sim.config.strategy`).
    ``spool``: a folder for the per-tick records (:mod:`pushsim.sim.plants.spool`); None keeps
    them in memory.
    """
    wall0 = time.perf_counter()
    scenario, model_zmp = apply_strategy(scenario, strategy)
    omega = params.omega
    timing = timing_of(scenario)
    opts = options_of(scenario, omega, **(options or {}))
    gains = Gains.from_poles(omega)
    walker = Walker(timing, opts, gains.alpha, model_zmp=model_zmp)
    clock = PushClock(scenario.push if pushes is None else pushes, scenario.gait)
    pushes = clock.pushes  # a robot-clock push's start set when its phase begins
    pending = list(range(len(pushes))) if shadows else []
    shadow_runs: dict[int, tuple] = {}
    act = LipState(walker.des.x.copy(), np.zeros(2))
    n = int(round(scenario.duration / DT))
    records = Spool(spool)
    rec = {k: records.array((n, 2), 0.0) for k in ("p_ref", "p_mod", "virt", "dx", "xi_act",
                                                   "xi_des", "delta")}
    force_rec = records.array((n, 3), 0.0)
    feet_rec = records.array((n, 2, 2), 0.0)
    fell, fall_time, fall_reason = False, None, None
    last = n
    for k in range(n):
        t = k * DT
        records.advance(k)
        for i in clock.due(pending, t):  # fork before the push acts
            pending.remove(i)
            shadow_runs[i] = shadow(walker, t, 2.0 * timing.step_time, DT)
        p_ref = walker.tick(t)
        clock.tick(t, walker.phase, t + DT)
        des = walker.des
        poly = walker.polygon()
        out = stabilize(gains, des.x - act.x, des.v - act.v, p_ref, poly)
        f = np.sum([p.force(t) for p in pushes], axis=0) if pushes else np.zeros(3)
        rec["p_ref"][k], rec["p_mod"][k], rec["virt"][k] = p_ref, out.modified, out.virt
        rec["dx"][k] = des.x - act.x
        rec["xi_act"][k], rec["xi_des"][k] = act.dcm(omega), des.dcm(omega)
        rec["delta"][k] = walker.in_force.delta
        force_rec[k] = f
        feet_rec[k] = [walker.feet[LEFT].xy, walker.feet[RIGHT].xy]
        fall_reason = lip_fall(act, poly, opts)
        if fall_reason is not None:
            fell, fall_time, last = True, t, k + 1
            break
        act = lip_step(act, out.modified, DT, omega, params.push_accel(pushes, t))
        walker.advance(out.virt, DT)
        if progress is not None and k % 100 == 0:
            progress(t)
    sl = slice(0, last)
    trace = Trace(t=np.arange(last) * DT, force=force_rec[sl], p_ref=rec["p_ref"][sl],
                  p_mod=rec["p_mod"][sl], virt=rec["virt"][sl], dx=rec["dx"][sl],
                  xi_act=rec["xi_act"][sl], xi_des=rec["xi_des"][sl], feet=feet_rec[sl],
                  delta=rec["delta"][sl], replans=walker.replans, plans=walker.plans,
                  shadows=shadow_runs)
    return RunResult(trace=trace, fell=fell, fall_time=fall_time, fall_reason=fall_reason,
                     steps_taken=walker.steps_taken, wall_time=time.perf_counter() - wall0,
                     solver=walker.planner.solver_name, mass=params.mass, timing=walker.timing,
                     pushes=clock.applied())
