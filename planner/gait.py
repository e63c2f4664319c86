"""Gait clock and the heuristic conversion: velocity command -> footsteps and timing.

The paper's planner first converts the commanded direction and speed into
footsteps and timing "by a heuristic conversion" (its section VI-B), then
optimizes ZMP and footsteps. This module is that conversion, with the gait
clock of the scenario contract: step ``k`` occupies ``[start + k T, start + (k+1) T)``,
double support (DS) first — the weight moves onto the stance foot — then
single support (SS) while the other foot swings and lands at the end of the
step. Step 0 swings ``first_swing``; the feet alternate. After ``steps`` steps
a final DS moves the weight to the middle of the feet and the robot stands.

The clock can be re-timed (:meth:`Timing.retimed`, step timing): a :class:`Retime` gives
step k's single support and step k+1's double support other lengths, and every later
phase moves by the difference. With no retimes every phase time is computed exactly as
by the fixed clock above, to the bit.

Heuristic (one rule, re-based on where the stance foot actually is): the
swing foot of step k lands at ``stance ⊕ R(yaw_s + r T) [vx T, s·width + vy T]``
with the command ``(vx, vy, r)`` in force at the start of step k, T the step
time and s = +1 for a left landing, -1 for a right one; the lateral offset is
kept at least ``min_width``. The last step lands beside the stance foot, so the
robot stops with its feet side by side. Planner types only: nothing here
imports the simulator.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np

from pushsim.planner.support import Foot

LEFT, RIGHT = 1, -1  # side signs: +1 left, -1 right (y of the foot relative to the body)
PhaseKind = Literal["stand", "ds", "ss"]


class Command(NamedTuple):
    """Velocity command from time ``t`` on: forward, lateral [m/s], yaw rate [rad/s]."""

    t: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0


class Phase(NamedTuple):
    """One support phase of the gait clock.

    Attributes:
        kind: "stand" (both feet, ZMP between them), "ds" (weight moving onto the
            stance foot of ``step``) or "ss" (the other foot swings).
        step: Step index (-1 before the first step; ``steps`` for the final DS/stand).
        t0: Start time [s].
        t1: End time [s] (inf for the final stand).
        stance: Side of the stance foot of ``step`` (0 when standing).
    """

    kind: PhaseKind
    step: int
    t0: float
    t1: float
    stance: int


class Retime(NamedTuple):
    """One re-timed step: other lengths for its single support and the next double support.

    Step ``step``'s single support lasts ``single_support`` and step ``step + 1``'s double
    support ``next_double_support`` [s], instead of the nominal lengths.
    """

    step: int
    single_support: float
    next_double_support: float


class Timing(NamedTuple):
    """The gait clock (the module docstring), in planner types.

    Attributes:
        start: Start of step 0 [s].
        step_time: T, one step [s].
        double_support_time: DS part of a step [s].
        first_swing: Side swinging in step 0 (+1 left, -1 right).
        steps: Steps before standing (None: never stop).
        width: Nominal lateral distance between the feet [m].
        min_width: Smallest lateral distance the heuristic produces [m].
        commands: Piecewise-constant commands, in time order.
        retimes: Steps whose single support (and the next double support) were
            re-timed, in step order, at most one per step (:meth:`retimed`).
    """

    start: float = 1.0
    step_time: float = 0.75
    double_support_time: float = 0.25
    first_swing: int = LEFT
    steps: int | None = None
    width: float = 0.18
    min_width: float = 0.16
    commands: tuple[Command, ...] = (Command(),)
    retimes: tuple[Retime, ...] = ()

    @property
    def single_support_time(self) -> float:
        """Single-support part of a nominal step [s]."""
        return self.step_time - self.double_support_time

    def _shift(self, k: int) -> float:
        """How much later than nominal step k starts [s] (the retimes before it)."""
        nominal_ss, nominal_ds = self.single_support_time, self.double_support_time
        shift = 0.0
        for r in self.retimes:
            if r.step < k:
                shift += r.single_support - nominal_ss
            if r.step + 1 < k:
                shift += r.next_double_support - nominal_ds
        return shift

    def _retime(self, k: int) -> Retime | None:
        return next((r for r in self.retimes if r.step == k), None)

    def double_support(self, k: int) -> float:
        """Length of step k's double support [s]."""
        r = self._retime(k - 1)
        return self.double_support_time if r is None else r.next_double_support

    def single_support(self, k: int) -> float:
        """Length of step k's single support [s]."""
        r = self._retime(k)
        return self.single_support_time if r is None else r.single_support

    def step_start(self, k: int) -> float:
        """Start of step k (of its double support) [s]."""
        t0 = self.start + k * self.step_time
        return t0 + self._shift(k) if self.retimes else t0

    def _plain(self, k: int) -> bool:
        """Whether step k and the start of step k + 1 are where the fixed clock has them."""
        return not self.retimes or (self._shift(k + 1) == 0.0 and self._shift(k) == 0.0
                                    and self._retime(k - 1) is None
                                    and self._retime(k) is None)

    def retimed(self, k: int, single_support: float, next_double_support: float) -> Timing:
        """This clock with step k re-timed.

        Step k's single support and step k+1's double support get the given lengths [s]
        (replacing an earlier retime of step k).

        Raises:
            ValueError: A length that is not positive and finite.
        """
        for name, v in (("single_support", single_support),
                        ("next_double_support", next_double_support)):
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"retime of step {k}: {name} must be positive, got {v!r}")
        rest = tuple(r for r in self.retimes if r.step != k)
        new = tuple(sorted((*rest, Retime(k, float(single_support),
                                          float(next_double_support)))))
        return self._replace(retimes=new)

    def swing(self, k: int) -> int:
        """Side that swings in step k (lands at the end of step k)."""
        return self.first_swing if k % 2 == 0 else -self.first_swing

    def command_at(self, t: float) -> Command:
        """The command in force at t (zero velocity before the first)."""
        active = Command()
        for c in self.commands:
            if c.t <= t:
                active = c
        return active

    def phase(self, step: int, kind: PhaseKind) -> Phase:
        """The phase ``kind`` of ``step`` (use step = -1 for the first stand)."""
        if step < 0:
            return Phase("stand", -1, -math.inf, self.start, 0)
        if self._plain(step):
            t0 = self.start + step * self.step_time
            t_ds, t_end = t0 + self.double_support_time, t0 + self.step_time
        else:
            t0 = self.step_start(step)
            t_ds = t0 + self.double_support(step)
            t_end = self.step_start(step + 1)
        if self.steps is not None and step >= self.steps:
            if kind == "ds":
                return Phase("ds", self.steps, t0, t_ds, 0)
            return Phase("stand", self.steps, t_ds, math.inf, 0)
        if kind == "ds":
            return Phase("ds", step, t0, t_ds, -self.swing(step))
        return Phase("ss", step, t_ds, t_end, -self.swing(step))

    def phase_at(self, t: float) -> Phase:
        """The phase in force at time t (phases are half-open, [t0, t1))."""
        if t < self.start:
            return self.phase(-1, "stand")
        k = math.floor((t - self.start) / self.step_time + 1e-12)
        if self.retimes:  # from the nominal step to the one whose span holds t
            k = max(k, 0)
            while k > 0 and self.step_start(k) > t:
                k -= 1
            while self.step_start(k + 1) <= t and (self.steps is None or k < self.steps):
                k += 1
        if self.steps is not None and k >= self.steps:
            final = self.phase(self.steps, "ds")
            return final if t < final.t1 else self.phase(self.steps, "stand")
        ds = self.phase(k, "ds")
        return ds if t < ds.t1 else self.phase(k, "ss")

    def next_phase(self, ph: Phase) -> Phase | None:
        """The phase after ``ph`` (None after the final stand)."""
        if ph.kind == "stand":
            return None if ph.step >= 0 else self.phase(0, "ds")
        if ph.kind == "ds":
            return self.phase(ph.step, "ss" if ph.stance else "stand")
        return self.phase(ph.step + 1, "ds")

    def is_last_step(self, k: int) -> bool:
        """Whether step k is the last before standing."""
        return self.steps is not None and k == self.steps - 1

    def landing(self, k: int, stance: Foot) -> Foot:
        """Nominal landing of the swing foot of step k, from the stance foot (the heuristic)."""
        side = self.swing(k)
        if self.is_last_step(k):
            vx = vy = rate = 0.0
        else:
            c = self.command_at(self.step_start(k))
            vx, vy, rate = c.vx, c.vy, c.yaw_rate
        T = self.step_time
        yaw = stance.yaw + rate * T
        lateral = side * max(self.min_width, side * (side * self.width + vy * T))
        cy, sy = math.cos(yaw), math.sin(yaw)
        dx, dy = vx * T, lateral
        return Foot(stance.x + cy * dx - sy * dy, stance.y + sy * dx + cy * dy, yaw)


def stand_point(left: Foot, right: Foot) -> np.ndarray:
    """ZMP while standing: midway between the ankle points [m]."""
    return 0.5 * (left.xy + right.xy)
