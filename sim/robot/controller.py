"""The robot's controller, one control tick (500 Hz): sense, estimate, stabilize, feet, IK.

It reads only sensors (``data.sensordata``, through :class:`pushsim.sim.robot.realism.Sensing`:
noisy and late as the scenario's ``[robot]`` and ``[sensors]`` say) and writes only
joint targets; the true state never reaches it, and its models of the robot carry the
scenario's mass errors and know nothing of a payload. The wiring, in order:

1. :class:`pushsim.sim.robot.walker.Walker`: phase bookkeeping, re-plans (the planner
   process), the ZMP reference; at each touch-down the foothold is re-based by leg
   odometry;
2. :class:`pushsim.sim.robot.sensors.SensorMap`: IMU inclination, ankle F/T, encoders;
3. :class:`pushsim.sim.robot.estimator.ComEstimator`: the CoM through the measured
   kinematics from the stance foot, so ``Delta x`` is the paper's inclination
   error (its Fig. 4) through the whole chain;
4. the stabilizer (:mod:`pushsim.stabilizer`): (36) with saturation and the virtual
   ZMP (37) and the IK reference's angular momentum rate into the desired model (the
   planner gets the DCM shifted by that momentum); the modified ZMP distributed to per-foot CoP
   targets and a load split that realize it; the ankle damping control tilting each
   loaded foot; the foot force difference control realizing the split in double support;
5. the swing foot on :class:`pushsim.sim.robot.swing.Swing` toward the plan's landing,
   levelled against the measured lean (:mod:`pushsim.stabilizer.level`);
6. IK (:class:`pushsim.sim.robot.ik.WholeBodyIK`): desired CoM, upright pelvis and torso,
   feet, posture -> joint targets for the position servos.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import mujoco
import numpy as np

from pushsim.planner.gait import LEFT, RIGHT, Timing
from pushsim.planner.support import Foot, Sole, polygon
from pushsim.sim.config.gait import options_of, timing_of
from pushsim.sim.config.scenario import CONTROL_TICK, Scenario
from pushsim.sim.planning.planner_process import Mode, PlannerClient
from pushsim.sim.robot.conventions import yaw_between
from pushsim.sim.robot.estimator import ComEstimator
from pushsim.sim.robot.ik import WholeBodyIK
from pushsim.sim.robot.realism import Sensing, mass_factors, realism_of
from pushsim.sim.robot.sensors import SensorMap
from pushsim.sim.robot.walker import Walker
from pushsim.stabilizer import FootCompliance, ForceDifference, Gains, distribute, stabilize
from pushsim.stabilizer.hip import Hip, HipParams, deadzone, to_heading, to_world
from pushsim.stabilizer.laws import (
    handover_pole,
    momentum_accel,
    momentum_dcm_offset,
    momentum_velocity,
)
from pushsim.stabilizer.level import level_swing

G = 9.81
SIDE_NAME = {LEFT: "left", RIGHT: "right"}
LANDED_Z_DECAY = 0.1  # [s] a landed foot's levelled height returns to the floor's
LEVEL_IN = 0.25  # fraction of single support over which the swing foot is levelled in
REBASE_HOLD = 4  # control ticks the reference's angular momentum is held after a re-base
SEEK_LOAD = 0.05  # share of the weight below which a landed foot has not found the ground
SEEK_MAX = 0.03  # [m] deepest a landed foot is lowered to find it


def _smoothstep(s: float) -> float:
    """0 below 0, 1 above 1, C1 in between."""
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


class WholeBodyParams(NamedTuple):
    """Controller settings of the whole-body loop, with why each is what it is.

    Attributes:
        plan_margin: The planner plans the ZMP inside the soles shrunk by this [m], so
            that the stabilizer has room to move it: with the full sole the plan puts
            the ZMP 3 cm from the outer edge when walking in place and every model
            error tips the robot over it. Per edge, measured on the on-the-spot map
            (2026-12-23, robot, tol 1 N·s; stabilizer/README.md, "Open"): 1 cm on every
            edge raised the pushes toward the stance side (in the middle of single
            support by 1.6-2.6 N·s) and lowered those toward the swing side and late
            diagonal ones (by up to 3.6, 135° late in single support 37.0 -> 33.4); 1 cm
            on the outer edges only did the opposite (toward the swing side up to +2.4,
            toward the stance side down to -3.4); 1 cm only while recovering (from a
            re-plan that moved a landing over 2 cm, through the next step's single
            support) left 13 of 15 cells measured as they were. The margin acts through
            the unpushed gait, which it shapes, not through room during a recovery.
        stab_margin: The modified ZMP is saturated to the soles shrunk by this [m].
            5 mm (it was 1 cm until the desired model knew the legs' angular
            momentum): measured on both maps against 1 cm, 22 of 32 cells higher
            walking at 0.3 m/s (by up to 4.3 N·s) and 21 of 32 on the spot (up to
            3.5), none lower by more than 0.6 N·s. Shrinking the plan's margin
            to 2 cm as well lowered 20 cells on the spot and 15 walking, 12 of them
            by 1.2-4.1 N·s (late single support above all), so it stays 3 cm.
        alpha: A fixed second pole of the stabilizer [1/s] (stabilizer/README.md); None:
            scheduled by the time to the next touch-down
            (:func:`pushsim.stabilizer.laws.handover_pole`), from omega, as on the two-LIP
            model, up to ``alpha_max``. It was a fixed 8 /s while the robot's everyday
            model errors were large (walking forward fell after 13 steps at omega); with
            the foot force difference control and swing-foot levelling every walking
            scenario walks at omega. Measured on the maps: at omega the pushes survived in
            double support and early in single support rose by 1-7 N·s, but late ones
            toward the stance side fell (walking, diagonally backward late in single
            support, 32 -> 22 N·s): the error reached the planner too late to move the
            landing. The schedule keeps both (README).
        alpha_max: The fastest scheduled pole [1/s] (the old fixed one).
        handover: Time constants of the pole before the touch-down: the pole is omega
            until 1/omega = 0.3 s before it, then rises to hand the error over (measured on
            walking cells at 0.3 m/s, 2 was worse early in single support, by up to
            3.7 N·s sideways, and no better late).
        damping: Ankle damping D of :class:`pushsim.stabilizer.FootCompliance` [N·m·s/rad].
        velocity_filter: Time constant of the CoM-velocity estimate's low-pass [s].
        force_damping: D of :class:`pushsim.stabilizer.ForceDifference` [N·s/m] (None:
            off). Without it, walking on the spot the measured ZMP lagged the modified one
            by 40-60 ms through each weight transfer, the CoM overshot 3-5 mm sideways
            into single support, and the lateral modified ZMP saturated 30 % of the time
            (virtual ZMP up to 46 mm); with 1e4 the lateral virtual ZMP is 0 there. 5e3
            (2026-12-24, the feet twice as quick to a load error): both robot maps higher
            in sum at each of three push timings (walking +4.7 to +7.2 N·s, on the spot
            +3.9 to +9.5), walking backward in the middle of single support 67.4 -> 70.4
            N·s (stabilizer/README.md, "How sensitive the maps are").
        swing_level: The swing foot's target turned against the measured lean
            (:mod:`pushsim.stabilizer.level`), so it lands flat where planned. Without
            it, pushes in the middle and late in single support made the foot strike toe
            or edge first and bounce the robot off the floor; with it the robot's
            middle-of-single-support cells on the spot rose from 15-29 to 39-64 N·s
            (forward, toward the swing side, backward; README).
        momentum: Gain of the whole body's angular momentum terms (0: off): the desired
            model integrates the CoM acceleration the IK reference's angular momentum
            rate adds to the LIP, and the planner is given the DCM shifted by what that
            momentum will give back (:func:`pushsim.stabilizer.laws.momentum_accel`,
            :func:`pushsim.stabilizer.laws.momentum_dcm_offset`; stabilizer/README.md).
            1 is the physics; walking forward unpushed it took the CoM's distance to the
            desired model from 16.4 to 3.4 mm at most and the modified ZMP's margin in
            single support from 4.0 to 15.4 mm; 0.5 was measured on map cells, worse.
        momentum_filter: Time constant of the angular momentum's low-pass [s].
        ground_seek: Speed [m/s] at which a landed foot that carries nothing in its
            double support is lowered until it does (:meth:`Controller._seek_ground`;
            0: off). A push that rolls the robot away from the landing foot leaves it
            hanging 5-10 mm above the floor through the whole double support (on the
            spot, 37 N·s at 315° late in single support), and the other foot then lifts
            carrying 81 % of the weight. Unpushed it never acts (walking at 0.3 m/s:
            0 ticks). With the exact load split of
            :func:`pushsim.stabilizer.distribution.distribute` and without it, that cell
            fell at 36 N·s; with it 40 survives, as before the exact split (README).
        fallback_margin: The margin [m] of the soles the planner falls back to when no
            strict plan keeps the ZMP inside the ones shrunk by ``plan_margin``
            (``Options.fallback_sole``, status "full_sole"; None: no fallback, straight
            to the relaxed QP). The stabilizer's own margin: a plan past it is one the
            stabilizer would saturate anyway. A push that needs the sole's last 3 cm then
            gets a strict plan that uses them instead of a relaxed one that does not
            capture; unpushed walking never needs it (planner/README.md).
        hip: The hip strategy's constants (:mod:`pushsim.stabilizer.hip`): the trunk
            stores the angular momentum a push gives beyond the reference's; None: the
            trunk is held upright (``full`` and its ablations; ``hip``, ``timing`` and
            ``timing+crossover`` set it, :func:`pushsim.sim.config.strategy.upper_body`).
        push_momentum: Gain on the push's angular momentum in the stabilizer's CoM
            velocity (0: off; 1 is the physics). The measured centroidal angular momentum
            beyond the IK reference's (and beyond what the hip strategy's trunk holds)
            becomes CoM velocity as the ground takes it out, ``(L_y, -L_x) / (m z)``
            (:func:`pushsim.stabilizer.laws.momentum_velocity`), within about 0.2 s of a
            torso push; the stabilizer is given it at once (:meth:`Controller._push_velocity`).
        push_deadband: The excess [N·m·s], per axis of the heading frame, left out of
            ``push_momentum``: unpushed, walking at 0.3 m/s, the measured pitch momentum
            runs up to 1.18 N·m·s past the reference's at each lift-off (the servos' lag),
            and with 1.5 unpushed runs are bit for bit those without the term.
        yaw_momentum: Cost of the IK reference's centroidal yaw momentum
            (:class:`pushsim.sim.robot.ik.WholeBodyIK`; 0: none). A swing leg sent to a landing a
            push moved swings its 16.5 kg at a lateral offset from the CoM: walking at
            0.3 m/s, 40 N·s diagonally backward toward the swing side in the middle of
            single support, the reference's yaw momentum went to +2.7 N·m·s within 0.16 s
            while the robot's stayed near -1.6; the stance sole must supply that rate
            (about 29 N·m) against the floor's torsional friction, and it spun. With the
            cost the upper body turns against the swing and the robot survives it; on the
            maps (against 0) walking 11 of 32 cells higher, that one 36.2 -> 51.3 N·s
            (57 -> 80 %), on the spot 10, none lower by more than 1.1 N·s. A cost of 10
            lost 6.5 N·s on the spot backward in the middle of single support (scanned:
            54-60 N·s fell, where 52-56 survived without the row).
        level_time: Time constant [s] over which the estimator learns the IMU's tilt
            error from the loaded soles, which lie flat on the floor
            (:meth:`pushsim.sim.robot.estimator.ComEstimator.level`; None: the IMU as it reads).
    """

    plan_margin: float = 0.03
    stab_margin: float = 0.005
    alpha: float | None = None
    alpha_max: float = 8.0
    handover: float = 1.0
    damping: float = 150.0
    velocity_filter: float = 0.02
    force_damping: float | None = 5.0e3
    swing_level: bool = True
    momentum: float = 1.0
    momentum_filter: float = 0.01
    ground_seek: float = 0.1
    fallback_margin: float | None = 0.005
    hip: HipParams | None = None
    level_time: float | None = 1.0
    push_momentum: float = 1.0
    push_deadband: float = 1.5
    yaw_momentum: float = 3.0

    def soles(self) -> tuple[Sole, Sole | None, Sole]:
        """The soles the margins make: planned in, the planner's fallback, stabilized in."""
        fallback = None if self.fallback_margin is None else Sole(margin=self.fallback_margin)
        return Sole(margin=self.plan_margin), fallback, Sole(margin=self.stab_margin)


class Controller:
    """The robot's controller for one control tick: sense, stabilize, place the feet, IK.

    It reads only sensors (:class:`pushsim.sim.robot.sensors.SensorMap`) and writes only joint
    targets; the true state never reaches it.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, scenario: Scenario,
                 params: WholeBodyParams, planner_mode: Mode, stabilizer_on: bool,
                 compliance_on: bool, model_zmp: bool = True):
        real = realism_of(scenario)
        factors = mass_factors(model, real.mass_error, scenario.seed)
        self.sensing = Sensing(model, real, scenario.seed, CONTROL_TICK)
        self.sensors = SensorMap(model)
        self.ik = WholeBodyIK(knees_apart=scenario.planner.crossover, mass_factors=factors,
                              yaw_momentum=params.yaw_momentum)
        self.omega = math.sqrt(G / self.ik.com_height)
        timing = timing_of(scenario)
        plan_sole, fallback, self.sole = params.soles()
        opts = options_of(scenario, self.omega, sole=plan_sole, fallback_sole=fallback)
        self.params = params
        self.gains = Gains.from_poles(self.omega, params.alpha)  # None: omega until scheduled
        self.client = PlannerClient(timing, opts, planner_mode)
        self.walker = Walker(timing, opts, self.gains.alpha,
                             feet=(Foot(0.0, 0.09), Foot(0.0, -0.09)), planner=self.client,
                             model_zmp=model_zmp)
        # the robot starts still in its home pose, where its own model puts the CoM
        self.walker.des = self.walker.des._replace(x=self.ik.com_position()[:2])
        self.estimator = ComEstimator(params.velocity_filter, factors, params.level_time)
        self.compliance = FootCompliance(params.damping)
        self.force_diff = None if params.force_damping is None else \
            ForceDifference(params.force_damping)
        self.stabilizer_on, self.compliance_on = stabilizer_on, compliance_on
        self.swing_level = params.swing_level
        self._imu_ik = self.ik.model.site("imu").id
        self.hip = None if params.hip is None else Hip(params.hip)
        self._yaw = 0.0  # the IK's heading of the last tick (the hip strategy's frame)
        self._landed_z = {LEFT: 0.0, RIGHT: 0.0}  # levelled height at touch-down, decaying
        self._seek = {LEFT: 0.0, RIGHT: 0.0}  # how far a landed foot is lowered to find the floor
        self._ang: np.ndarray | None = None  # low-passed reference angular momentum x, y
        self._ang_hold = 0  # ticks it is held after a touch-down's re-base
        self.landing_error: list[float] = []
        self.tick_ms = 0.0  # the last tick's time [ms] (sensors to joint targets)

    def step(self, t: float, data: mujoco.MjData, dt: float) -> dict:
        """One control tick at time t; sets ``data.ctrl``; returns what it decided."""
        walker = self.walker
        steps_before = walker.steps_taken
        p_ref = walker.tick(t)
        if walker.steps_taken > steps_before:
            self._rebase()
            self._ang_hold = REBASE_HOLD
        tick0 = time.perf_counter()
        holds = [walker.feet[LEFT].xy, walker.feet[RIGHT].xy]
        r = self.sensors.read(self.sensing.read(data.sensordata), self.estimator, holds)
        weights = self._weights(r)
        x_est, v_est = self.estimator.update(r.quat, r.q, holds, weights, dt)
        self.estimator.level(weights, dt)
        measured = self._measured_momentum(r, dt)
        v_eff = v_est + self._push_velocity(measured)
        dx, dv = walker.des.x - x_est, walker.des.v - v_eff
        if self.params.alpha is None:  # the pole that hands a push over before the landing
            self.gains = Gains.from_poles(self.omega, handover_pole(
                self.omega, self._time_to_landing(t), self.params.handover,
                self.params.alpha_max))
            walker.virt_rate = self.gains.alpha
        if self.stabilizer_on:
            out = stabilize(self.gains, dx, dv, p_ref, polygon(walker.support(), self.sole))
            virt, p_mod = out.virt, out.modified
        else:
            virt, p_mod = np.zeros(2), p_ref.copy()
        trunk = self._trunk(measured, dt)
        walker.advance(virt, dt, self._momentum_accel(dt))
        targets = self._feet(t, r, p_mod, dt)
        yaw = yaw_between(targets["left"][1], targets["right"][1])  # follows the swing
        self.ik.solve(walker.des.x, targets, yaw, dt, trunk)
        self._yaw = yaw
        data.ctrl[:] = self.ik.joint_targets()
        self.tick_ms = 1e3 * (time.perf_counter() - tick0)
        return {"p_ref": p_ref, "p_mod": p_mod, "virt": virt, "dx": dx, "x_est": x_est,
                "readings": r, "trunk": trunk}

    def _measured_momentum(self, r, dt: float) -> np.ndarray | None:
        """The measured centroidal angular momentum x, y [N·m·s], world; None when unused."""
        if self.hip is None and self.params.push_momentum == 0.0:
            return None
        return self.estimator.angular_momentum(r.quat, r.q, r.gyro, dt)[:2]

    def _push_velocity(self, measured: np.ndarray | None) -> np.ndarray | np.floating:
        """What the push's angular momentum will add to the CoM's velocity [m/s], world.

        The measured centroidal angular momentum beyond the IK reference's (and beyond
        what the hip strategy's trunk holds), past ``params.push_deadband`` in each axis
        of the heading frame, through :func:`pushsim.stabilizer.laws.momentum_velocity`,
        times ``params.push_momentum``. The ground takes it out within a fraction of a
        second, and the CoM then has that velocity as well: the stabilizer is given it
        at once instead of when it shows in the CoM. Zero for ``REBASE_HOLD`` ticks after
        a touch-down, when the reference's momentum jumps to the re-based foothold (as
        for the hip strategy), and inside the deadband (unpushed, every tick).
        """
        gain = self.params.push_momentum
        if measured is None or gain == 0.0 or self._ang_hold > 0:
            return np.float64(0.0)
        excess = to_heading(measured - self.ik.angular_momentum[:2], self._yaw)
        if self.hip is not None:
            excess = excess - self.hip.stored
        over = deadzone(excess, self.params.push_deadband)
        if not over.any():
            return np.float64(0.0)
        return gain * momentum_velocity(to_world(over, self._yaw), self.ik.mass,
                                        self.ik.com_height)

    def _trunk(self, measured: np.ndarray | None, dt: float) -> tuple[float, float] | None:
        """The hip strategy's trunk turn (roll, pitch) [rad], or None (upright).

        The measured centroidal angular momentum against the IK reference's of the last
        tick, in the heading frame (:mod:`pushsim.stabilizer.hip`); none for
        ``REBASE_HOLD`` ticks after a touch-down, whose re-based foothold makes the
        reference's momentum jump (unpushed, up to 10.6 N·m·s). In single support a
        roll toward the swing foot's side is left to the step, which the planner moves
        out to meet it: storing that too cost pushes toward the swing side in the middle
        and late in single support up to 8.3 N·s on the maps (stabilizer/README.md).
        """
        if self.hip is None or measured is None:
            return None
        excess = to_heading(measured - self.ik.angular_momentum[:2], self._yaw)
        ph = self.walker.phase
        if ph.kind == "ss" and excess[0] * ph.stance > 0.0:  # a roll toward the swing side
            excess[0] = 0.0
        if self._ang_hold > 0:  # the reference jumped to the re-based foothold: not a motion
            excess[:] = 0.0
        roll, pitch = self.hip.update(excess, dt)
        return (float(roll), float(pitch)) if self.hip.active else None

    def _momentum_accel(self, dt: float) -> np.ndarray:
        """What the reference's angular momentum adds to the desired model's CoM [m/s²].

        :func:`pushsim.stabilizer.laws.momentum_accel` of the IK reference's centroidal
        angular momentum rate, times ``params.momentum``: the desired model then moves
        the CoM as the whole body does with its ZMP at the modified one, instead of the
        stabilizer moving that ZMP to make up for the swing leg. ``L`` is low-passed
        first, and held for ``REBASE_HOLD`` ticks after a touch-down: the reference jumps
        to the re-based foothold then (up to 10 N·m·s for one tick walking at 0.3 m/s),
        which is no motion of the robot's.
        """
        ang = self.ik.angular_momentum[:2]
        if self.hip is not None:  # the push's stored momentum is not the ground's doing
            ang = ang - to_world(self.hip.stored, self._yaw)
        if self._ang is None:
            self._ang = ang.copy()
        before = self._ang.copy()
        if self._ang_hold > 0:  # the reference jumps to the re-based foothold: not a motion
            self._ang_hold -= 1
        else:
            self._ang += (ang - self._ang) * (dt / (self.params.momentum_filter + dt))
        rate = (self._ang - before) / dt
        gain, mass, height = self.params.momentum, self.ik.mass, self.ik.com_height
        self.walker.dcm_offset = gain * momentum_dcm_offset(self._ang, mass, height, self.omega)
        return gain * momentum_accel(rate, mass, height)

    def _seek_ground(self, side: int, ph, load: float, dt: float) -> None:
        """Lower a landed foot that carries nothing in its double support until it does.

        The foot the weight moves onto (the stance foot of the step's double support) is
        lowered at ``params.ground_seek`` while its sensor reads less than ``SEEK_LOAD``
        of the weight, at most ``SEEK_MAX``; it keeps that depth while loaded and returns
        to the floor's height with ``LANDED_Z_DECAY`` once its double support is over.
        """
        speed = self.params.ground_seek
        if speed <= 0.0:
            return
        if ph.kind == "ds" and ph.stance == side:
            if load < SEEK_LOAD * self.ik.mass * G:
                self._seek[side] = min(self._seek[side] + speed * dt, SEEK_MAX)
        else:
            self._seek[side] *= 1.0 - dt / (LANDED_Z_DECAY + dt)

    @property
    def timing(self) -> Timing:
        """The gait clock in force: the walker's (the one source of truth; it may be re-timed)."""
        return self.walker.timing

    def _time_to_landing(self, t: float) -> float:
        """Time [s] to the next touch-down whose landing the planner can move (inf: none)."""
        ph, timing = self.walker.phase, self.timing
        if ph.kind == "ss":
            return ph.t1 - t
        if ph.kind == "ds" and (timing.steps is None or ph.step < timing.steps):
            return ph.t1 - t + timing.single_support(ph.step)
        return math.inf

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
        split = distribute(ph, walker.feet, p_mod, self.sole) if self.compliance_on else None
        cops = split.cops if split is not None else {LEFT: None, RIGHT: None}
        lift = {LEFT: 0.0, RIGHT: 0.0}
        if self.force_diff is not None and split is not None:
            share = split.share if ph.kind == "ds" else None
            lift = self.force_diff.update(share, r.left.force_z, r.right.force_z, dt)
        targets = {}
        for side in (LEFT, RIGHT):
            foot = walker.feet[side]
            wrench = r.left if side == LEFT else r.right
            if ph.kind == "ss" and side == -ph.stance:
                assert walker.swing_out is not None  # walker.advance sets it in a swing
                xyyaw, z = walker.swing_out  # moved by walker.advance, toward the plan
                tilt = self.compliance.update(side, wrench, None, dt)  # relaxing to flat
                pos, yaw = np.array([xyyaw[0], xyyaw[1], z]), xyyaw[2]
                if self.swing_level:
                    stance = walker.feet[ph.stance]
                    ref = self.ik.cfg.data.site_xmat[self._imu_ik].reshape(3, 3)
                    lpos, lyaw, lroll, lpitch = level_swing(
                        r.attitude, ref, np.array([stance.x, stance.y, 0.0]),
                        pos, yaw)
                    # from lift-off (the foot as the stance left it) into the levelled pose
                    # over the first LEVEL_IN of the swing; the foot lands as levelled, the
                    # ankle control and the height go on from there (no jump at either end)
                    w = _smoothstep((t - ph.t0) / (LEVEL_IN * (ph.t1 - ph.t0)))
                    turn = math.remainder(lyaw - yaw, math.tau)  # across +-pi
                    pos, yaw = pos + w * (lpos - pos), yaw + w * turn
                    tilt = (1.0 - w) * tilt + w * np.array([lroll, lpitch])
                    self.compliance.tilt[side] = tilt
                    self._landed_z[side] = pos[2] - z
                else:
                    tilt = np.zeros(2)
                targets[SIDE_NAME[side]] = (pos, yaw, float(tilt[0]), float(tilt[1]))
            else:
                roll, pitch = self.compliance.update(side, wrench, cops[side], dt, foot.yaw)
                self._landed_z[side] *= 1.0 - dt / (LANDED_Z_DECAY + dt)
                self._seek_ground(side, ph, wrench.force_z, dt)
                targets[SIDE_NAME[side]] = (
                    np.array([foot.x, foot.y,
                              lift[side] + self._landed_z[side] - self._seek[side]]),
                    foot.yaw, roll, pitch)
        return targets
