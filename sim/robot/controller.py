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
4. the stabilizer's laws (:mod:`pushsim.stabilizer`; this module wires them and holds
   no law of its own): (36) with saturation and the virtual ZMP (37), its second pole
   scheduled by the time to the touch-down (``handover_pole``); the IK reference's
   angular momentum into the desired model and the planner's DCM
   (:class:`~pushsim.stabilizer.momentum.MomentumFeed`) and a push's measured one into
   the CoM velocity (:func:`~pushsim.stabilizer.momentum.push_velocity`); the trunk's
   momentum storage (:mod:`pushsim.stabilizer.hip`, the ``hip`` strategies); the modified
   ZMP distributed to per-foot CoP targets and a load split that realize it; the ankle
   damping control tilting each loaded foot; the foot force difference control realizing
   the split in double support; ground seeking (:mod:`pushsim.stabilizer.ground`);
5. the swing foot on :class:`pushsim.sim.robot.swing.Swing` toward the plan's landing,
   levelled against the measured lean (:mod:`pushsim.stabilizer.level`);
6. IK (:class:`pushsim.sim.robot.ik.WholeBodyIK`): desired CoM, upright pelvis and torso,
   feet, posture -> joint targets for the position servos.

The constants are :class:`pushsim.sim.config.controller.WholeBodyParams` (a scenario's
``[controller]`` table).
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import mujoco
import numpy as np

from pushsim.planner.gait import LEFT, RIGHT, Timing
from pushsim.planner.support import Foot, polygon
from pushsim.sim.config.controller import WholeBodyParams
from pushsim.sim.config.gait import options_of, timing_of
from pushsim.sim.config.scenario import CONTROL_TICK, Scenario
from pushsim.sim.planning.planner_process import Mode, PlannerClient
from pushsim.sim.robot.conventions import yaw_between
from pushsim.sim.robot.estimator import ComEstimator, anchor_weights
from pushsim.sim.robot.ik import WholeBodyIK
from pushsim.sim.robot.realism import Sensing, mass_factors, realism_of
from pushsim.sim.robot.sensors import Readings, SensorMap
from pushsim.sim.robot.walker import Walker
from pushsim.stabilizer import FootCompliance, ForceDifference, Gains, distribute, stabilize
from pushsim.stabilizer.ground import GroundSeek
from pushsim.stabilizer.hip import Hip, to_world, trunk_excess
from pushsim.stabilizer.laws import handover_pole
from pushsim.stabilizer.level import level_in, level_swing
from pushsim.stabilizer.momentum import MomentumFeed, push_velocity

G = 9.81
SIDE_NAME = {LEFT: "left", RIGHT: "right"}
LANDED_Z_DECAY = 0.1  # [s] a landed foot's levelled height returns to the floor's
REBASE_HOLD = 4  # control ticks the reference's angular momentum is held after a re-base
SEEK_LOAD = 0.05  # share of the weight below which a landed foot has not found the ground
SEEK_MAX = 0.03  # [m] deepest a landed foot is lowered to find it


class Tick(NamedTuple):
    """What one control tick decided (world frame, x and y components [m])."""

    p_ref: np.ndarray  # the plan's ZMP reference
    p_mod: np.ndarray  # the modified ZMP, saturated to the soles
    virt: np.ndarray  # the virtual ZMP (37)
    dx: np.ndarray  # the inclination error Delta x = x_des - x_est (36)
    x_est: np.ndarray  # the estimated CoM
    readings: Readings  # what the sensors read this tick
    trunk: tuple[float, float] | None  # the hip strategy's trunk turn (roll, pitch) [rad]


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
                              yaw_momentum=params.yaw_momentum,
                              com_height_cost=params.com_height_cost)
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
        self.ground = GroundSeek(params.ground_seek, SEEK_LOAD * self.ik.mass * G, SEEK_MAX,
                                 LANDED_Z_DECAY)
        self.feed = MomentumFeed(params.momentum, params.momentum_filter, self.ik.mass,
                                 self.ik.com_height, self.omega)
        self._ang_hold = 0  # ticks the momentum terms are held after a touch-down's re-base
        self.landing_error: list[float] = []
        self.tick_ms = 0.0  # the last tick's time [ms] (sensors to joint targets)

    def step(self, t: float, data: mujoco.MjData, dt: float) -> Tick:
        """One control tick at time t [s]; sets ``data.ctrl``; returns what it decided."""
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
        held = self._ang_hold > 0
        v_eff = v_est + self._push_velocity(measured, held)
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
        trunk = self._trunk(measured, held, dt)
        walker.advance(virt, dt, self._momentum_accel(held, dt))
        targets = self._feet(t, r, p_mod, dt)
        yaw = yaw_between(targets["left"][1], targets["right"][1])  # follows the swing
        self.ik.solve(walker.des.x, targets, yaw, dt, trunk)
        self._yaw = yaw
        data.ctrl[:] = self.ik.joint_targets()
        self.tick_ms = 1e3 * (time.perf_counter() - tick0)
        return Tick(p_ref=p_ref, p_mod=p_mod, virt=virt, dx=dx, x_est=x_est, readings=r,
                    trunk=trunk)

    def _measured_momentum(self, r, dt: float) -> np.ndarray | None:
        """The measured centroidal angular momentum x, y [N·m·s], world; None when unused."""
        if self.hip is None and self.params.push_momentum == 0.0:
            return None
        return self.estimator.angular_momentum(r.quat, r.q, r.gyro, dt)[:2]

    def _push_velocity(self, measured: np.ndarray | None, held: bool
                       ) -> np.ndarray | np.floating:
        """:func:`pushsim.stabilizer.momentum.push_velocity` of this tick [m/s], world.

        Zero when the measured momentum is not read, the term is off, or ``held``.
        """
        gain = self.params.push_momentum
        if measured is None or gain == 0.0 or held:
            return np.float64(0.0)
        stored = None if self.hip is None else self.hip.stored
        return push_velocity(measured, self.ik.angular_momentum[:2], self._yaw, stored, gain,
                             self.params.push_deadband, self.ik.mass, self.ik.com_height)

    def _trunk(self, measured: np.ndarray | None, held: bool, dt: float
               ) -> tuple[float, float] | None:
        """The hip strategy's trunk turn (roll, pitch) [rad], or None (upright).

        :func:`pushsim.stabilizer.hip.trunk_excess` into :class:`pushsim.stabilizer.hip.Hip`.
        """
        if self.hip is None or measured is None:
            return None
        ph = self.walker.phase
        excess = trunk_excess(measured, self.ik.angular_momentum[:2], self._yaw,
                              ph.stance if ph.kind == "ss" else None, held)
        roll, pitch = self.hip.update(excess, dt)
        return (float(roll), float(pitch)) if self.hip.active else None

    def _momentum_accel(self, held: bool, dt: float) -> np.ndarray:
        """:class:`pushsim.stabilizer.momentum.MomentumFeed` of this tick [m/s²].

        The reference's angular momentum less what the hip strategy's trunk stores (the
        push's, not the ground's doing); its DCM offset goes to the walker's requests.
        The re-base hold counts down here, after every term of the tick has read it.
        """
        ang = self.ik.angular_momentum[:2]
        if self.hip is not None:
            ang = ang - to_world(self.hip.stored, self._yaw)
        accel = self.feed.update(ang, held, dt)
        if held:
            self._ang_hold -= 1
        self.walker.dcm_offset = self.feed.dcm_offset
        return accel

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

    def _weights(self, r: Readings) -> list[float]:
        """:func:`pushsim.sim.robot.estimator.anchor_weights` of this tick's phase and loads."""
        return anchor_weights(self.walker.phase, r.left.force_z, r.right.force_z)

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
                    levelled = level_swing(r.attitude, ref,
                                           np.array([stance.x, stance.y, 0.0]), pos, yaw)
                    pos, yaw, tilt = level_in(t, ph.t0, ph.t1, pos, yaw, tilt, levelled)
                    self.compliance.tilt[side] = tilt
                    self.ground.touch(side, pos[2] - z)
                else:
                    tilt = np.zeros(2)
                targets[SIDE_NAME[side]] = (pos, yaw, float(tilt[0]), float(tilt[1]))
            else:
                roll, pitch = self.compliance.update(side, wrench, cops[side], dt, foot.yaw)
                g = self.ground
                g.stance(side, ph.kind == "ds" and ph.stance == side, wrench.force_z, dt)
                targets[SIDE_NAME[side]] = (
                    np.array([foot.x, foot.y, lift[side] + g.landed[side] - g.depth[side]]),
                    foot.yaw, roll, pitch)
        return targets
