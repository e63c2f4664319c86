"""The pushes as a run applies them: on the gait's clock, or started by the robot's own phase.

A push on the gait's clock (the default) has its start ``t`` from the nominal schedule
before the run. A push on the robot's clock (``clock = "robot"``) starts ``at`` times
the gait's nominal phase duration after the robot's walker begins step ``step``'s
phase (its swing, or its double support with ``in = "double_support"``): where the
timing layer or a slow landing has moved the robot's schedule off the nominal one,
the push still meets the phase it names. That is how IHMC's push tests place a push:
a delay of a fraction of the nominal swing time after the swing foot lifts
(``AvatarQuickPushRecoveryWalkingTest``, ``applyForceDelayed``).

Both plants hold their pushes in a :class:`PushClock` and ask it each control tick.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from pushsim.planner.gait import Phase
from pushsim.sim.config.scenario import Gait, Push

_KIND = {"single_support": "ss", "double_support": "ds"}


class PushClock:
    """The run's pushes, each with its start as it acts (a robot-clock push: unset till due).

    ``pushes`` is the list the plant reads every tick (forces, shadows): a robot-clock
    push sits there with an infinite start, which no tick reaches, until the tick its
    phase begins on the robot (:meth:`tick`) gives it its start.
    """

    def __init__(self, pushes: Sequence[Push], gait: Gait):
        self.given = list(pushes)
        self.pushes = [p if p.clock == "gait" else p.model_copy(update={"t": math.inf})
                       for p in pushes]
        # per robot-clock push: (index, step, phase kind, delay after the phase begins [s])
        self._waiting = [(i, p.step, _KIND[p.phase or "single_support"],
                          _at(p) * (gait.double_support_time if p.phase == "double_support"
                                    else gait.single_support_time))
                         for i, p in enumerate(pushes) if p.clock == "robot"]

    def tick(self, t: float, phase: Phase, earliest: float) -> None:
        """The walker's phase at time ``t`` [s]: start the robot-clock pushes it begins.

        A push starts no sooner than ``earliest`` [s] (the next tick: the plant forks a
        push's shadow on the tick before it acts). Called every control tick: no work
        once no push waits, and no allocation while one does until its phase begins.
        """
        started: list | None = None
        for entry in self._waiting:
            i, step, kind, delay = entry
            if phase.step == step and phase.kind == kind:
                start = max(earliest, phase.t0 + delay)
                self.pushes[i] = self.given[i].model_copy(update={"t": start})
                started = [entry] if started is None else [*started, entry]
        for entry in started or ():
            self._waiting.remove(entry)

    def due(self, pending: list[int], t: float) -> Sequence[int]:
        """Those of ``pending`` (indices) whose push starts by ``t``, in order of start."""
        for i in pending:  # the common tick: none due, nothing built
            if self.pushes[i].start <= t + 1e-9:
                break
        else:
            return ()
        return sorted((i for i in pending if self.pushes[i].start <= t + 1e-9),
                      key=lambda i: (self.pushes[i].start, i))

    def applied(self) -> list[Push]:
        """The pushes as run: a robot-clock push with the start it had.

        One whose phase the robot never reached (it fell, or the run ended first) never
        acted; it is given back as given, at its gait-clock time.
        """
        never = {i for i, *_ in self._waiting}
        return [self.given[i] if i in never else p for i, p in enumerate(self.pushes)]


def _at(p: Push) -> float:
    """A robot-clock push's ``at`` (Push's validator: a robot-clock push has step and at)."""
    assert p.at is not None and p.step is not None
    return p.at
