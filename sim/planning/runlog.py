"""A run's per-re-plan records: each re-plan and each accepted plan, a hundred a second.

:class:`Replan` is one re-plan, :class:`PlanRecord` one accepted plan.

:class:`ReplanLog` and :class:`PlanLog` keep them in typed columns rather than as a
list of tuples of Python objects: 42 B a re-plan and 20 B a plan against 181 B and
226 B (tracemalloc), 100 of each a simulated second; a plan's footsteps and the rest
it shares with the plan before are kept once. Both read as the lists they replace:
``len``, indexing, slicing and iteration give :class:`Replan` and ``(t, PlanRecord)``
with the values appended, to the bit.
"""

from __future__ import annotations

from array import array
from collections.abc import Iterator, Sequence
from typing import NamedTuple, overload

import numpy as np

from pushsim.planner.gait import Timing
from pushsim.planner.planner import Footstep, Plan
from pushsim.planner.support import Foot


class Replan(NamedTuple):
    """One re-plan's record: when, status, QP and cycle time [ms], iterations.

    ``candidates``: re-timed clocks and step regions the planner tried for it (step
    timing, crossover steps; 0 without). ``capped``: its QP solves stopped at their
    iteration limit (``Plan.capped``).
    """

    t: float
    status: str
    solve_ms: float
    cycle_ms: float
    iterations: int
    candidates: int = 0
    capped: int = 0


class PlanRecord(NamedTuple):
    """What a run keeps of an accepted plan: its footsteps and how it changed them.

    A :class:`Plan` without its ZMP pieces (``durations``, ``w``: a re-plan's bulk),
    which nothing reads once a newer plan is in force. Kept for every re-plan (100 Hz),
    so a record shares its ``footsteps`` and ``delta`` with the previous record's when
    they are equal: on a long walk most re-plans keep the footsteps of the last.
    """

    t0: float
    footsteps: tuple[Footstep, ...]
    delta: np.ndarray  # (2,) [m], read-only
    changed_step: int | None
    status: str
    polished: bool
    timing: Timing | None
    crossover: int
    delta2: np.ndarray = np.zeros(2)  # (2,) [m]: the next landing's own change (capture_steps 2)

    @classmethod
    def of(cls, plan: Plan, previous: PlanRecord | None = None) -> PlanRecord:
        """``plan``'s record; equal parts taken from ``previous`` (memory)."""
        steps = tuple(plan.footsteps)
        if previous is not None and steps == previous.footsteps:
            steps = previous.footsteps
        if previous is not None and np.array_equal(plan.delta, previous.delta):
            delta = previous.delta
        else:
            delta = np.array(plan.delta, float)
            delta.flags.writeable = False
        delta2 = plan.delta2
        if previous is not None and np.array_equal(delta2, previous.delta2):
            delta2 = previous.delta2
        elif delta2.any():
            delta2 = np.array(delta2, float)
            delta2.flags.writeable = False
        return cls(plan.t0, steps, delta, plan.changed_step, plan.status, plan.polished,
                   plan.timing, plan.crossover, delta2)

    def landing(self, step: int) -> Foot | None:
        """Planned landing of ``step`` (after the change), or None if outside the horizon."""
        for f in self.footsteps:
            if f.step == step:
                return f.foot
        return None


class ReplanLog(Sequence[Replan]):
    """Every re-plan's :class:`Replan` (module docstring)."""

    def __init__(self) -> None:
        self._t, self._solve, self._cycle = array("d"), array("d"), array("d")
        self._iterations, self._candidates, self._capped = array("q"), array("q"), array("q")
        self._status = array("B")  # index into _names
        self._names: list[str] = []

    def append(self, r: Replan) -> None:
        """Record ``r``."""
        if r.status not in self._names:
            self._names.append(r.status)
        self._status.append(self._names.index(r.status))
        self._t.append(r.t)
        self._solve.append(r.solve_ms)
        self._cycle.append(r.cycle_ms)
        self._iterations.append(r.iterations)
        self._candidates.append(r.candidates)
        self._capped.append(r.capped)

    def column(self, field: str) -> np.ndarray:
        """One field of every re-plan, in order, as an array (``status``: the names)."""
        if field == "status":
            codes = np.frombuffer(self._status, np.uint8) if len(self) else np.zeros(0, int)
            return np.array(self._names + [""], dtype=object)[codes]
        floats = {"t": self._t, "solve_ms": self._solve, "cycle_ms": self._cycle}
        if field in floats:
            return np.array(floats[field], float)
        ints = {"iterations": self._iterations, "candidates": self._candidates,
                "capped": self._capped}
        return np.array(ints[field], np.int64)

    def _get(self, i: int) -> Replan:
        return Replan(self._t[i], self._names[self._status[i]], self._solve[i], self._cycle[i],
                      self._iterations[i], self._candidates[i], self._capped[i])

    def __len__(self) -> int:
        return len(self._t)

    @overload
    def __getitem__(self, i: int) -> Replan: ...
    @overload
    def __getitem__(self, i: slice) -> list[Replan]: ...

    def __getitem__(self, i: int | slice) -> Replan | list[Replan]:
        if isinstance(i, slice):
            return [self._get(j) for j in range(*i.indices(len(self)))]
        return self._get(range(len(self))[i])

    def __iter__(self) -> Iterator[Replan]:
        return (self._get(j) for j in range(len(self)))


class PlanLog(Sequence[tuple[float, PlanRecord]]):
    """Every accepted plan as ``(t, PlanRecord)``, applied at ``t`` (module docstring)."""

    def __init__(self) -> None:
        self._t, self._t0 = array("d"), array("d")
        self._body = array("I")  # index into _bodies: the record but its t0
        self._bodies: list[tuple] = []

    def append(self, item: tuple[float, PlanRecord]) -> None:
        """Record plan ``item[1]``, applied at ``item[0]``."""
        t, rec = item
        body = tuple(rec)[1:]
        last = self._bodies[-1] if self._bodies else None
        if last is None or not all(a is b or (type(a) in (int, bool, str, type(None))
                                              and type(a) is type(b) and a == b)
                                   for a, b in zip(body, last, strict=True)):
            self._bodies.append(body)
        self._body.append(len(self._bodies) - 1)
        self._t.append(t)
        self._t0.append(rec.t0)

    def last(self) -> PlanRecord | None:
        """The last plan recorded, None if none."""
        return self[-1][1] if len(self) else None

    def _get(self, i: int) -> tuple[float, PlanRecord]:
        return self._t[i], PlanRecord(self._t0[i], *self._bodies[self._body[i]])

    def __len__(self) -> int:
        return len(self._t)

    @overload
    def __getitem__(self, i: int) -> tuple[float, PlanRecord]: ...
    @overload
    def __getitem__(self, i: slice) -> list[tuple[float, PlanRecord]]: ...

    def __getitem__(self, i: int | slice
                    ) -> tuple[float, PlanRecord] | list[tuple[float, PlanRecord]]:
        if isinstance(i, slice):
            return [self._get(j) for j in range(*i.indices(len(self)))]
        return self._get(range(len(self))[i])

    def __iter__(self) -> Iterator[tuple[float, PlanRecord]]:
        return (self._get(j) for j in range(len(self)))
