"""What a whole-body run records for its fall analysis (:mod:`pushsim.sim.outputs.fall`).

Per control tick, from the true state (these records never reach the controller) and
from the controller's own outputs:

* each sole's true position, tilt from the vertical and heading (yaw), and each foot's
  measured normal force (F/T);
* the IK reference's misses: CoM in x, y and each sole's position [m];
* the largest actuator force as a share of its limit, and which actuator;
* the swing's demand: the peak speed and acceleration the rest of its horizontal
  motion needs, and the landing's distance from the stance foot;
* every ``CAPTURE_EVERY`` ticks, how far the true DCM is outside the capture region
  of the gait from then (:func:`pushsim.planner.limits.capture_region`: the ZMP
  anywhere in the full soles, every landing free to change within the planner's
  step region), 0 inside.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

from pushsim.planner.limits import capture_distance
from pushsim.planner.reach import quintic_demands
from pushsim.planner.support import Sole
from pushsim.sim.plants.spool import Spool

CAPTURE_EVERY = 50  # control ticks (0.1 s at 500 Hz) between capture-region checks
DEMAND_BATCH = 50  # swing ticks whose demands are computed together (0.4 ms; 500: 3.6 ms)


class Health(NamedTuple):
    """A run's health records (module docstring); per-tick arrays, time ``t``."""

    t: np.ndarray  # (N,) [s]
    sole: np.ndarray  # (N, 2, 3) true sole positions, left and right [m]
    sole_tilt: np.ndarray  # (N, 2) true sole tilt from the vertical [rad]
    sole_yaw: np.ndarray  # (N, 2) true sole heading about the vertical [rad]
    force_z: np.ndarray  # (N, 2) measured normal force per foot [N]
    ik_error: np.ndarray  # (N, 3) IK misses: CoM (x, y), left sole, right sole [m]
    torque_share: np.ndarray  # (N,) largest |actuator force| / its limit
    torque_actuator: np.ndarray  # (N,) which actuator (index)
    swing: np.ndarray  # (N, 3) swing demand: peak speed, peak acc, landing reach; nan
    capture: np.ndarray  # (M, 2) (t, DCM distance outside the capture region [m])
    actuators: tuple[str, ...] = ()
    weight: float = 0.0  # [N] the robot's weight


def empty() -> Health:
    """No records (the two-LIP model, or a run from before the records existed)."""
    z = np.zeros(0)
    return Health(z, np.zeros((0, 2, 3)), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)),
                  np.zeros((0, 3)), z, np.zeros(0, int), np.zeros((0, 3)), np.zeros((0, 2)))


class HealthRecorder:
    """Fills a :class:`Health` tick by tick."""

    def __init__(self, model: mujoco.MjModel, n: int, spool: Spool | None = None):
        self.sites = [model.site("left_sole_site").id, model.site("right_sole_site").id]
        limit = np.abs(model.actuator_forcerange).max(axis=1)
        self.limit = np.where(model.actuator_forcelimited.astype(bool) & (limit > 0), limit,
                              np.inf)
        self.names = tuple(model.actuator(i).name for i in range(model.nu))
        self.weight = float(np.sum(model.body_mass)) * 9.81
        spool = spool or Spool()  # the arrays (pushsim.sim.plants.spool: on disk for a long run)
        self.sole = spool.array((n, 2, 3))
        self.tilt = spool.array((n, 2))
        self.yaw = spool.array((n, 2))
        self.fz = spool.array((n, 2))
        self.ik = spool.array((n, 3))
        self.share = spool.array((n,), 0.0)
        self.which = spool.array((n,), 0, int)
        self.swing = spool.array((n, 3))
        self._capture: list[tuple] = []  # (t, timing, feet, DCM, reach, lateral, centre)
        self._pending: list[tuple] = []  # (k, swing p, v, a, target, time left) per tick

    def record(self, k: int, t: float, dt: float, data: mujoco.MjData, ctl, readings,
               xi_true: np.ndarray) -> None:
        """Tick k at time t: the true state in ``data``, the controller after its step.

        ``dt``: the step's length (the swing is then at t + dt).
        """
        for j, site in enumerate(self.sites):
            self.sole[k, j] = data.site_xpos[site]
            r = data.site_xmat[site]
            self.tilt[k, j] = math.acos(max(-1.0, min(1.0, float(r[8]))))
            self.yaw[k, j] = math.atan2(float(r[3]), float(r[0]))
        self.fz[k] = readings.left.force_z, readings.right.force_z
        e = ctl.ik.errors
        self.ik[k] = e["com"], e["left"], e["right"]
        share = np.abs(data.actuator_force) / self.limit
        self.which[k] = int(np.argmax(share))
        self.share[k] = float(share[self.which[k]])
        w = ctl.walker
        goal = w.swing_goal()
        if goal is not None:  # the demand is computed a batch at a time (_demands)
            stance = w.feet[w.phase.stance]
            sw = w.swing
            self._pending.append((k, sw.p[0], sw.p[1], sw.v[0], sw.v[1], sw.a[0], sw.a[1],
                                  goal.x, goal.y, sw.remaining(t + dt)))
            self.swing[k, 2] = math.hypot(goal.x - stance.x, goal.y - stance.y)
            if len(self._pending) >= DEMAND_BATCH:
                self._demands()
        if k % CAPTURE_EVERY == 0:  # measured in result(): 1.3 ms a check, off the tick
            opts = w.options
            self._capture.append((ctl.omega, ctl.timing, t, dict(w.feet), xi_true.copy(),
                                  opts.max_reach, opts.min_lateral, opts.reach_center))

    def _demands(self) -> None:
        """The pending ticks' swing demands, a batch at a time.

        :func:`quintic_demands`: the bits of :meth:`pushsim.sim.robot.swing.Swing.demand` called
        each tick.
        """
        if not self._pending:
            return
        rows = np.array(self._pending)
        self._pending = []
        k = rows[:, 0].astype(int)
        self.swing[k, 0], self.swing[k, 1] = quintic_demands(
            rows[:, 1:3], rows[:, 3:5], rows[:, 5:7], rows[:, 7:9], rows[:, 9])

    def result(self, t: np.ndarray) -> Health:
        """The records of the ticks at times ``t`` (the run's first len(t) ticks)."""
        self._demands()
        n = len(t)
        capture = [(t_c, capture_distance(omega, timing, t_c, feet, xi, Sole(), reach, lateral,
                                          centre))
                   for omega, timing, t_c, feet, xi, reach, lateral, centre in self._capture]
        return Health(t, self.sole[:n], self.tilt[:n], self.yaw[:n], self.fz[:n], self.ik[:n],
                      self.share[:n], self.which[:n], self.swing[:n],
                      np.array(capture, float).reshape(-1, 2), self.names, self.weight)
