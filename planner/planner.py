"""One re-plan: gait clock + footsteps -> horizon -> QP (35) -> a plan, with fallbacks.

The planner is a pure function of its :class:`Request` (plus the solver's warm
start), so it can run in its own process, be restarted, and replay bit for bit.

Horizon (paper section IV): the rest of the current phase plus
``horizon_steps`` steps, ``pieces_per_step`` polynomial pieces per step (DS and
SS by default). Desired positions (24): the ZMP at the stance ankle at every
single-support start and at the horizon end. After the horizon the nominal
gait goes on (:mod:`pushsim.planner.cyclic`): its DCM gives ``xi_target``.

The changeable footstep is the first landing in the horizon that is not frozen
(a swing foot within ``freeze`` seconds of touch-down keeps its landing). Every
later footstep is re-based on it by the heuristic, so it moves with it: regions
and pins on it and on later feet shift by Delta, the DS onto it ramps (33).

Failure handling, in order (each counted by the caller from ``Plan.status``):
"solved" — the paper's QP (with step timing or crossover steps on, on a re-timed
clock or in another step region if need be); "full_sole" — with
``Options.fallback_sole`` (the robot's, which plans inside soles shrunk by a margin
so that its stabilizer has room), no strict QP had a solution inside ``sole``, and
the same QP on the fuller soles has one; "relaxed" — the QP was infeasible or
unsolved, so the cyclic criterion became a heavy penalty (rho = 1e6 per m² of DCM
error at the horizon end): the best recovery the support regions and step limits
allow (on the fuller soles if it has none on ``sole``; then on those without the leg's
reach at touch-down, ``Options.leg_reach``, when the state lets no ZMP meet it; with
``Options.capture_steps`` 2, every relaxed plan changes one landing, the paper's);
"failed" — that too failed: the caller keeps the plan in force. Each QP solve stops after
``Options.solve_iterations`` (DAQP): a solve stopped there counts as unsolved, the
fallbacks go on, and ``Plan.capped`` counts it.
"""

from __future__ import annotations

import bisect
import math
import time
import warnings
from collections import OrderedDict
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from pushsim.planner.basis import subdivision, subdivision_cached, time_row
from pushsim.planner.com import com_free
from pushsim.planner.cyclic import tail_xi
from pushsim.planner.gait import Phase, Timing, stand_point
from pushsim.planner.qp import (
    Landing,
    LegCheck,
    Legs,
    Piece,
    Pin,
    Problem,
    Shift,
    assemble,
    free_index,
    leg_bounded,
    n_wf,
    reduce,
    refresh,
    start_columns,
    structural_pattern,
    structure_key,
    unpack,
    unpack_second,
)
from pushsim.planner.reach import SwingLimits, motion_end, reachable_box, warp
from pushsim.planner.solvers import ITERATION_LIMIT, Backend, Solution, make_backend
from pushsim.planner.support import Foot, HalfPlanes, Sole, region

MATRIX_CACHE = 512  # assembled QPs (and their OSQP solvers) kept, least recently used out
RELAX_RHO = 1.0e6  # [1/m²] weight of the relaxed cyclic criterion (fallback 1)
TAIL_TIME = 8.0  # [s] nominal tail summed for xi_target; e^(-omega * 8) < 1e-11
MIN_REMAINING = 0.03  # [s] no re-plan closer than this to a phase change (piece too short)
CROSS_DCM = 0.0  # [m] a crossover is tried only with the DCM this far past the stance ankle
# [iterations] at most per QP solve (DAQP): a solve stopped there is unsolved and the
# fallbacks go on; 2.4-7.5 ms at 8-25 us an iteration, where the most one solve has needed
# in any scenario, test or benchmark is 112 (planner/README.md, "The iteration limit")
SOLVE_ITERATIONS = 300


class Options(NamedTuple):
    """Planner settings (the scenario's [planner] table plus robot geometry)."""

    omega: float
    footstep_optimization: bool = True
    degree: int = 9
    pieces_per_step: int = 2
    horizon_steps: int = 2
    mu: float = 1.0e3
    epsilon: float = 1.0e3
    solver: str = "daqp"
    subdivisions: int = 2
    freeze: float = 0.05  # [s] landing fixed this close to touch-down
    sole: Sole = Sole()
    max_reach: float = 0.4  # [m] the step region's circumradius (planner/README.md)
    min_lateral: float = 0.16
    # [m] the step region's centre, this far across from the stance ankle toward the
    # landing foot's side: 0 the paper's octagon about the ankle; the kinematic region is
    # centred a hips' spacing across (pushsim.sim.robot.step_region)
    reach_center: float = 0.0
    # [m] one leg's reach from under its hip, and a hip's distance across from the CoM:
    # the changeable landing is kept within that reach of its hip at touch-down (0: not;
    # pushsim.planner.qp.Legs; the kinematic region sets both)
    leg_reach: float = 0.0
    hip_offset: float = 0.0
    # step timing (planner/README.md, "Step timing"): when the strict QP has no
    # solution on the clock in force, the step in force may be re-timed within these bounds
    timing: bool = False
    min_swing: float = 0.3  # [s] single support
    max_swing: float = 1.0  # [s]
    min_double_support: float = 0.1  # [s]
    # re-timing only ever shortens the step in force's single support (IHMC's swing
    # speed-up); off, a longer one is a candidate too, nearest to the clock in force first
    speed_up_only: bool = False
    # multi-step capture (beyond the paper): 2 makes the landing after the changeable one
    # changeable too, on top of it (pushsim.planner.qp.Problem.second); 1 the paper's
    capture_steps: int = 1
    capture_price: float = 1.0  # the second landing's mu and epsilon over the first's
    swing_limits: SwingLimits = SwingLimits()
    # crossover steps (planner/README.md, "Crossover steps"): when no clock
    # (re-timed, if timing is on) has a solution, the landing may cross the stance foot
    crossover: bool = False
    crossover_clearance: float = 0.03  # [m] between the soles, along the stance foot
    max_crossing: float = 0.12  # [m] farthest past the stance ankle a crossed foot lands
    crossover_regions: tuple[int, ...] = (-1,)  # behind only: see planner/README.md
    # the soles a strict plan may use when none keeps the ZMP inside ``sole`` (None: no
    # such fallback; the robot plans inside soles shrunk by a margin, planner/README.md)
    fallback_sole: Sole | None = None
    # per solve (DAQP stops a solve on its limit's iteration, solved or not); None: DAQP's
    # own (10000)
    solve_iterations: int | None = SOLVE_ITERATIONS

    def farthest(self) -> float:
        """The farthest a landing may be from the stance ankle [m] (the step region's edge)."""
        return self.max_reach + self.reach_center

    def keep_out(self) -> tuple[float, float]:
        """The keep-out box of a crossing foot's ankle: half-lengths [m] along and across.

        About the stance ankle, in its frame: both soles' lengths, both half-widths, plus
        ``crossover_clearance`` (the crossover region's ``clear_x`` is the first).
        """
        sole, gap = self.sole, self.crossover_clearance
        return sole.back + sole.front + gap, 2.0 * sole.half_width + gap


# single-support lengths a re-timed step may take [s] (inside the bounds in Options)
SWING_CANDIDATES = (0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.75, 1.0)


class Request(NamedTuple):
    """What the controller sends for a re-plan.

    Attributes:
        t: Time now [s].
        xi: DCM of the desired model now [m], (2,).
        p0: ZMP reference now: position, velocity, acceleration, (3, 2).
        left, right: Where the feet are (the last landings) [m, rad].
        swing_landing: Landing in force for the foot swinging now (used once frozen).
        virt: Virtual ZMP now [m], (2,), and ``virt_rate`` its predicted decay [1/s] (38).
        swing_box: (lo, hi) [m], where the foot swinging now can still land within its
            speed and acceleration limits (:meth:`pushsim.sim.robot.swing.Swing.reachable`); it
            bounds that landing's change. None: no foot in the air.
        timing: The gait clock in force when the controller's has been re-timed
            (:meth:`pushsim.planner.gait.Timing.retimed`); the planner adopts it. None:
            the clock the planner has.
        swing_state: The foot in the air: its (x, y) position, velocity and acceleration
            (2,) each, the swing's start time [s], the fractions of the swing at which its
            horizontal motion starts and ends, when that motion started [s] (None: not
            yet), and the swing's phase now and its rate [1/s]; the planner bounds the
            landing with it for a re-timed step as the swing would then move
            (:func:`pushsim.planner.reach.motion_end`,
            :func:`~pushsim.planner.reach.reachable_box`). None: no foot in the air.
        com: CoM of the desired model now [m], (2,); with ``Options.leg_reach`` the landing
            is kept within the leg's reach of where the CoM will be at touch-down
            (:class:`pushsim.planner.qp.Legs`). None: not bounded so.
        crossed: (step, region) of the plan in force's changeable landing when it
            crosses the stance foot (region +1 / -1: in front of / behind it,
            :class:`pushsim.planner.qp.Landing`); a re-plan whose changeable landing is
            that step tries that region first. None: the paper's step region.
    """

    t: float
    xi: np.ndarray
    p0: np.ndarray
    left: Foot
    right: Foot
    swing_landing: Foot | None = None
    virt: np.ndarray = np.zeros(2)
    virt_rate: float = 0.0
    swing_box: tuple[np.ndarray, np.ndarray] | None = None
    timing: Timing | None = None
    swing_state: tuple | None = None
    crossed: tuple[int, int] | None = None
    com: np.ndarray | None = None


class Footstep(NamedTuple):
    """A planned landing: step index, side (+1 left), where (after the change), when [s]."""

    step: int
    side: int
    foot: Foot
    t_land: float


class Plan(NamedTuple):
    """A re-plan's result: ZMP pieces from ``t0`` and the footsteps in the horizon."""

    t0: float
    durations: np.ndarray
    w: np.ndarray  # (2, pieces, degree + 1), monomial coefficients of (13)
    footsteps: tuple[Footstep, ...]
    delta: np.ndarray  # (2,) footstep change of the changeable landing [m]
    changed_step: int | None  # (with capture_steps 2, the next landing moves by delta + delta2)
    status: str  # "solved" | "full_sole" | "relaxed" | "failed"
    solver_status: str
    solve_ms: float
    iterations: int  # of all the re-plan's QP solves (candidates and fallbacks included)
    cycle_ms: float
    polished: bool = True  # False: OSQP's polish failed, constraints hold to its eps (1e-4)
    timing: Timing | None = None  # the re-timed clock this plan is made on (None: unchanged)
    candidates: int = 0  # re-timed clocks and step regions tried for this plan
    crossover: int = 0  # step region of the changeable landing (Landing.region)
    ends: tuple[float, ...] = ()  # np.cumsum(durations) as floats (zmp; () from older code)
    capped: int = 0  # the re-plan's solves stopped at Options.solve_iterations (unsolved)
    delta2: np.ndarray = np.zeros(2)  # (2,) the second changeable landing's own change [m]

    def zmp(self, t: float, order: int = 0) -> np.ndarray:
        """ZMP reference (or its derivative) at time t [m, m/s, m/s²]; held after the horizon."""
        s = t - self.t0
        ends = self.ends or tuple(np.cumsum(self.durations).tolist())
        i = bisect.bisect_right(ends, s)  # np.searchsorted(ends, s, side="right")
        if i >= len(self.durations):
            i, tau = len(self.durations) - 1, 1.0
            if order:
                return np.zeros(2)
        else:
            start = ends[i] - self.durations[i]
            tau = max(0.0, (s - start) / self.durations[i])
        row = time_row(self.w.shape[2] - 1, tau, order, self.durations[i])
        return self.w[:, i] @ row

    def state(self, t: float) -> np.ndarray:
        """ZMP position, velocity, acceleration at t, (3, 2): the next plan's initial state."""
        return np.stack([self.zmp(t, k) for k in range(3)])

    def landing(self, step: int) -> Foot | None:
        """Planned landing of ``step`` (after the change), or None if outside the horizon."""
        for f in self.footsteps:
            if f.step == step:
                return f.foot
        return None


class _Built(NamedTuple):
    problem: Problem
    footsteps: tuple[Footstep, ...]  # nominal landings in the horizon
    changeable: int | None  # step whose landing may change (None: footsteps fixed)
    static_key: tuple  # equal keys: same regions, shifts, pins and step limits


def _split(phase: Phase, t: float, n: int) -> list[tuple[float, float]]:
    t0 = max(t, phase.t0)
    return [(t0 + (phase.t1 - t0) * k / n, t0 + (phase.t1 - t0) * (k + 1) / n) for k in range(n)]


class Planner:
    """Re-plans on request; keeps only the solver (warm start) between calls."""

    def __init__(self, timing: Timing, options: Options):
        self.timing = timing
        self.options = options
        self._backend: Backend = make_backend(options.solver)
        self._relaxed: Backend = make_backend(options.solver)
        self._patterns: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self._mats: OrderedDict[tuple, tuple] = OrderedDict()  # LRU of assembled QPs
        self._duals: tuple = (None, None)  # (structure, duals) of the last solve
        self._spent = 0  # QP iterations of the re-plan under way, all its solves
        self._capped = 0  # its solves stopped at Options.solve_iterations
        self._static: tuple[tuple | None, dict] = (None, {})
        self._built: dict[tuple, tuple[_Built, int]] = {}
        self._tails: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self._prev: tuple | None = None  # the last solution: warm-start source (see _guess)
        self._region = 0  # step region of the changeable landing being built (Landing.region)
        self._sole: Sole | None = None  # the soles being built with, if not options.sole
        self._single = False  # True: built with one changeable landing (the relaxed plans)

    @property
    def solver_name(self) -> str:
        """Name of the QP backend ("osqp" or "daqp")."""
        return self._backend.name

    def due(self, t: float) -> bool:
        """Whether a re-plan at t has a first piece long enough (see MIN_REMAINING)."""
        return self.timing.phase_at(t).t1 - t >= MIN_REMAINING

    def adopt(self, timing: Timing) -> None:
        """Plan on ``timing`` from now on (a re-timed gait clock).

        What was built on the clock before is dropped.
        """
        if timing != self.timing:
            self.timing = timing
            self._built.clear()
            self._tails.clear()

    # --- horizon ---------------------------------------------------------------------

    def build(self, req: Request) -> _Built:
        """The QP for one re-plan (exposed for tests and the benchmark).

        Memoized within a phase: only the current phase's pieces (their durations), the
        DCM, the ZMP state and the virtual-ZMP term change between its re-plans.
        """
        if req.timing is not None:
            self.adopt(req.timing)
        current = self.timing.phase_at(req.t)
        j = self._changeable(current, req.t)
        key = (current, req.left, req.right, req.swing_landing, j, self.timing.retimes,
               self._region, self._sole, self._single)
        hit = self._built.get(key)
        if hit is None:
            hit = self._built[key] = self._build(req)
            if len(self._built) > 16:
                self._built.pop(next(iter(self._built)))
        built, n_cur = hit
        prob = built.problem
        spans = self._current_spans(current, req.t, n_cur)
        pieces = tuple(pc._replace(duration=b - a) for pc, (a, b) in
                       zip(prob.pieces[:n_cur], spans, strict=True)) + prob.pieces[n_cur:]
        t_h = sum(pc.duration for pc in pieces)
        virt_xi = _virtual_xi(req.virt, req.virt_rate, t_h, self.options.omega)
        in_air = current.kind == "ss" and built.changeable == current.step and \
            prob.landing is not None and req.swing_box is not None
        free = None
        if prob.legs is not None and req.com is not None:
            ends = np.cumsum([0.0] + [pc.duration for pc in pieces])
            free = tuple(com_free(req.com, req.xi, float(ends[chk.pieces]), self.options.omega,
                                  req.virt, req.virt_rate) for chk in prob.legs.checks)
        return built._replace(problem=prob._replace(
            pieces=pieces, p0=np.asarray(req.p0), xi0=np.asarray(req.xi, float),
            xi_p_virt=virt_xi, landing_box=req.swing_box if in_air else None,
            com_free=free))

    def _current_spans(self, phase: Phase, t: float, n: int) -> list[tuple[float, float]]:
        if phase.kind == "stand" and phase.t1 == math.inf:
            start = max(t, phase.t0)
            return [(start, start + self.timing.step_time)]
        return _split(phase, t, n)

    def _build(self, req: Request) -> tuple[_Built, int]:
        tm, op = self.timing, self.options
        feet = {1: req.left, -1: req.right}
        coef = {1: 0.0, -1: 0.0}  # how much each foot moves with Delta
        coef2 = {1: 0.0, -1: 0.0}  # and with Delta2 (multi-step capture)
        current = tm.phase_at(req.t)
        j = self._changeable(current, req.t)
        j2 = self._second(j)
        n_ds, n_ss = op.pieces_per_step // 2, op.pieces_per_step - op.pieces_per_step // 2
        pieces: list[Piece] = []
        pins: list[Pin] = []
        steps: list[Footstep] = []
        landing: Landing | None = None
        second: Landing | None = None
        phase: Phase | None = current
        count = 0
        n_current = 1
        last_point = np.zeros(2)
        last_shift = last_shift2 = 0.0
        checks: list[LegCheck] = []  # the legs' reach (Options.leg_reach): at touch-down
        while phase is not None and count <= 2 * op.horizon_steps:
            if phase.kind == "stand" and phase.t1 == math.inf:
                spans = [(max(req.t, phase.t0), max(req.t, phase.t0) + tm.step_time)]
            else:
                spans = _split(phase, req.t, n_ss if phase.kind == "ss" else n_ds)
            reg, shift, point, pshift = self._support(phase, feet, coef)
            _, shift2, _, pshift2 = self._support(phase, feet, coef2)
            for k, (a, b) in enumerate(spans):
                pieces.append(Piece(b - a, reg, _piece_shift(phase, shift, k, len(spans)),
                                    _piece_shift(phase, shift2, k, len(spans))))
            if count == 0:
                n_current = len(pieces)
            if phase.kind in ("ss", "stand") and phase.t0 > req.t + 1e-9:
                pins.append(Pin(len(pieces) - len(spans), 0.0, point, pshift, pshift2))
            last_point, last_shift, last_shift2 = point, pshift, pshift2
            if phase.kind == "ss":  # the swing foot lands at the end of this phase
                side = tm.swing(phase.step)
                stance = feet[-side]
                nom = tm.landing(phase.step, stance)
                held = req.swing_landing if phase.step != j and phase.t0 < req.t else None
                foot = held if held is not None else nom
                steps.append(Footstep(phase.step, side, foot, phase.t1))
                if phase.step == j:
                    landing = Landing(foot.xy, stance.xy, stance.yaw, float(side),
                                      op.max_reach, op.min_lateral, self._region,
                                      op.keep_out()[0], op.max_crossing, op.reach_center)
                    checks.append(LegCheck(foot.xy, stance.yaw, float(side), len(pieces), True))
                if phase.step == j2:  # its limits about the first landing, unmoved
                    second = Landing(foot.xy, stance.xy, stance.yaw, float(side),
                                     op.max_reach, op.min_lateral, 0, op.keep_out()[0],
                                     op.max_crossing, op.reach_center)
                feet[side] = foot
                coef[side] = 1.0 if phase.step == j else coef[-side]
                coef2[side] = 1.0 if phase.step == j2 else coef2[-side]
            if phase.t1 == math.inf:
                phase = None
                break
            phase = tm.next_phase(phase)
            count += 1
        pins.append(Pin(len(pieces) - 1, 1.0, last_point, last_shift, last_shift2))
        pins = _dedupe(pins)
        xi_target, tail_shift = self._tail(phase, feet, coef, last_point, last_shift)
        optimized = op.footstep_optimization
        if second is not None and optimized:
            tail_shift2 = self._tail(phase, feet, coef2, last_point, last_shift2)[1]
        else:
            second, tail_shift2 = None, None
        t_h = sum(pc.duration for pc in pieces)
        virt_xi = _virtual_xi(req.virt, req.virt_rate, t_h, op.omega)
        legs = Legs(op.leg_reach, op.hip_offset, tuple(checks)) \
            if op.leg_reach > 0.0 and checks and op.footstep_optimization else None
        problem = Problem(op.omega, op.degree, tuple(pieces), tuple(pins), np.asarray(req.p0),
                          np.asarray(req.xi, float), xi_target, tail_shift, virt_xi,
                          landing if optimized else None, op.mu, op.epsilon,
                          op.subdivisions, legs=legs, second=second, tail_shift2=tail_shift2,
                          price2=op.capture_price)
        static_key = (current, req.left, req.right, req.swing_landing, j, tm.retimes,
                      self._region, self._sole, self._single)
        return _Built(problem, tuple(steps), j if problem.landing is not None else None,
                      static_key), n_current

    def _second(self, j: int | None) -> int | None:
        """The second changeable landing's step (multi-step capture), or None."""
        if j is None or self.options.capture_steps < 2 or self._single:
            return None
        tm = self.timing
        return None if tm.steps is not None and j + 1 >= tm.steps else j + 1

    def _changeable(self, current: Phase, t: float) -> int | None:
        if not self.options.footstep_optimization:
            return None
        tm = self.timing
        k = current.step if current.kind in ("ds", "ss") else current.step + 1
        if current.kind == "stand" and current.step >= 0:
            return None
        if current.kind == "ss" and current.t1 - t < self.options.freeze:
            k += 1
        if tm.steps is not None and k >= tm.steps:
            return None
        return k

    def _support(self, phase: Phase, feet: dict[int, Foot], coef: dict[int, float]
                 ) -> tuple[HalfPlanes, Shift, np.ndarray, float]:
        """Region, its shift with Delta, the nominal ZMP point at its end and that point's shift."""
        sole = self._sole or self.options.sole
        if phase.kind == "ss":
            s = phase.stance
            return region((feet[s],), sole), coef[s], feet[s].xy, coef[s]
        both = region((feet[1], feet[-1]), sole)
        if phase.kind == "stand":
            mid = 0.5 * (coef[1] + coef[-1])
            return both, mid, stand_point(feet[1], feet[-1]), mid
        if phase.stance == 0:  # final DS: onto the middle
            s = self.timing.swing(phase.step - 1)  # the foot that landed last
            mid = 0.5 * (coef[1] + coef[-1])
            shift: Shift = (coef[-s], mid) if coef[1] != coef[-1] else mid
            return both, shift, stand_point(feet[1], feet[-1]), mid
        s = phase.stance
        shift = (coef[-s], coef[s]) if coef[1] != coef[-1] else coef[s]
        return both, shift, feet[s].xy, coef[s]

    def _tail(self, phase: Phase | None, feet: dict[int, Foot], coef: dict[int, float],
              point: np.ndarray, shift: float) -> tuple[np.ndarray, np.ndarray]:
        """xi_target and d xi_target / d Delta from the nominal gait after the horizon.

        Memoized: within a phase every re-plan has the same tail.
        """
        key = (phase, feet[1], feet[-1], coef[1], coef[-1], tuple(point), shift)
        if key not in self._tails:
            if len(self._tails) > 64:
                self._tails.clear()
            self._tails[key] = self._tail_sum(phase, feet, coef, point, shift)
        return self._tails[key]

    def _tail_sum(self, phase: Phase | None, feet: dict[int, Foot], coef: dict[int, float],
                  point: np.ndarray, shift: float) -> tuple[np.ndarray, np.ndarray]:
        tm = self.timing
        feet = dict(feet)
        coef = dict(coef)
        segs, dsegs = [], []
        t = 0.0
        while phase is not None and t < TAIL_TIME:
            if phase.t1 == math.inf:
                break
            duration = phase.t1 - phase.t0
            if phase.kind == "ss":
                end, dend = feet[phase.stance].xy, coef[phase.stance]
                side = tm.swing(phase.step)
                feet[side] = tm.landing(phase.step, feet[-side])
                coef[side] = coef[-side]
            elif phase.stance == 0:
                end, dend = stand_point(feet[1], feet[-1]), 0.5 * (coef[1] + coef[-1])
            else:
                end, dend = feet[phase.stance].xy, coef[phase.stance]
            segs.append((duration, point, end))
            dsegs.append((duration, np.full(2, shift), np.full(2, dend)))
            point, shift = end, dend
            t += duration
            phase = tm.next_phase(phase)
        omega = self.options.omega
        if not segs:  # standing for good: the ZMP stays where the horizon ends
            return np.asarray(point, float), np.full(2, shift)
        return tail_xi(segs, omega), tail_xi(dsegs, omega)

    # --- solve -----------------------------------------------------------------------

    def plan(self, req: Request) -> Plan:
        """Build, solve (with the fallbacks of the module docstring) and package a plan."""
        t_start = time.perf_counter()
        self._t = req.t
        self._spent = self._capped = 0
        op = self.options
        in_force = self._region_in_force(req)
        self._region = in_force
        try:
            built = self.build(req)
        finally:
            self._region = 0
        prob = built.problem
        key = structure_key(prob)
        status = "solved"
        sol, mats = self._solve(prob, key, None, built.static_key)
        retimed, tried, region = None, 0, in_force
        relaxed = None
        clocks = self._timing_candidates(req) if op.timing and not sol.found else []
        if not sol.found and op.timing:  # 1. re-timed clocks, in the step region in force
            found, tried = self._search(req, [(tm, in_force) for tm in clocks])
            if found is not None:
                retimed, region, built, sol, mats = found
                prob, key = built.problem, structure_key(built.problem)
        if not sol.found and op.crossover and built.changeable is not None:
            # 2. other step regions, if the region in force is what stops the landing
            relaxed = self._solve(prob, key, RELAX_RHO, built.static_key)
            others = self._regions(in_force, req, built, relaxed)[1:]
            found, n = self._search(req, [(tm, r) for tm in [None, *clocks] for r in others])
            tried += n
            if found is not None:
                retimed, region, built, sol, mats = found
                prob, key = built.problem, structure_key(built.problem)
        if not sol.found and op.fallback_sole is not None:  # 3. the soles' fuller area
            found, n = self._search(req, [(tm, in_force) for tm in [None, *clocks]],
                                    op.fallback_sole)
            tried += n
            if found is not None:
                retimed, region, built, sol, mats = found
                prob, key = built.problem, structure_key(built.problem)
                status = "full_sole"
        if not sol.found:  # 4. the relaxed QP on the clock and region in force
            status, region, retimed = "relaxed", in_force, None
            if prob.second is not None:  # one changeable landing (Multi-step capture)
                built = self._build_single(req, in_force, None)
                prob, key, relaxed = built.problem, structure_key(built.problem), None
            sol, mats = relaxed if relaxed is not None else \
                self._solve(prob, key, RELAX_RHO, built.static_key)
        if not sol.found and op.fallback_sole is not None:  # 5. relaxed, the fuller soles
            built = self._build_single(req, in_force, op.fallback_sole)
            prob = built.problem
            key = structure_key(prob)
            sol, mats = self._solve(prob, key, RELAX_RHO, built.static_key)
        if not sol.found and leg_bounded(prob):  # 6. relaxed, the leg's reach dropped
            status, region, retimed = "relaxed", in_force, None
            built = self._build_single(req._replace(com=None), in_force, op.fallback_sole)
            prob = built.problem
            key = structure_key(prob)
            sol, mats = self._solve(prob, key, RELAX_RHO, built.static_key)
        solve_ms = sol.solve_ms
        iters = self._spent
        if not sol.found:
            status = "failed"
            w = np.zeros((2, len(prob.pieces), prob.degree + 1))
            delta = delta2 = np.zeros(2)
        else:
            w, delta = unpack(sol.z, prob, mats)
            delta2 = unpack_second(sol.z, prob, mats)
        j = built.changeable
        steps = tuple(_moved(f, delta, delta2, j) for f in built.footsteps)
        durations = np.array([pc.duration for pc in prob.pieces])
        cycle_ms = 1e3 * (time.perf_counter() - t_start)
        return Plan(req.t, durations, w, steps, delta, j, status, sol.status, solve_ms,
                    iters, cycle_ms, sol.polished, retimed, tried,
                    region if j is not None else 0, tuple(np.cumsum(durations).tolist()),
                    self._capped, delta2)

    def _build_single(self, req: Request, region: int, sole: Sole | None) -> _Built:
        """A relaxed fallback's build: ``region``, ``sole`` (None: the plan's), one landing.

        One changeable landing, whatever ``capture_steps``: a relaxed plan's second
        landing swung by up to 0.5 m between re-plans on the robot (planner/README.md,
        "Multi-step capture").
        """
        self._region, self._sole, self._single = region, sole, True
        try:
            return self.build(req)
        finally:
            self._region, self._sole, self._single = 0, None, False

    # --- step timing -------------------------------------------------------------------

    def _timing_candidates(self, req: Request) -> list[Timing]:
        """Clocks with the step in force re-timed, nearest to the clock in force first.

        The step in force (in its double or single support) whose landing may still
        change: its single support one of SWING_CANDIDATES within [min_swing, max_swing]
        (with ``speed_up_only``, no longer than the clock in force's),
        ending at least ``freeze`` + MIN_REMAINING from now; the next double support
        nominal or ``min_double_support``.
        """
        tm, op = self.timing, self.options
        current = tm.phase_at(req.t)
        if current.kind not in ("ds", "ss") or current.stance == 0:
            return []
        k = current.step
        if self._changeable(current, req.t) != k or tm.is_last_step(k):
            return []
        ss0, ds0 = tm.single_support(k), tm.double_support(k + 1)
        ss_start = tm.phase(k, "ss").t0
        out = []
        for ss in SWING_CANDIDATES:
            if not op.min_swing - 1e-9 <= ss <= op.max_swing + 1e-9:
                continue
            if ss_start + ss - req.t < op.freeze + MIN_REMAINING:
                continue
            if op.speed_up_only and ss > ss0 + 1e-9:
                continue
            for ds in sorted({tm.double_support_time, op.min_double_support}):
                if abs(ss - ss0) < 1e-9 and abs(ds - ds0) < 1e-9:
                    continue
                out.append((abs(ss - ss0) + abs(ds - ds0), ss, ds))
        return [tm.retimed(k, ss, ds) for _, ss, ds in sorted(out)]

    def _region_in_force(self, req: Request) -> int:
        """The step region of the plan in force for this re-plan's changeable landing."""
        if not self.options.crossover or req.crossed is None:
            return 0
        step, region = req.crossed
        return region if self._changeable(self.timing.phase_at(req.t), req.t) == step else 0

    def _regions(self, first: int, req: Request, built: _Built, relaxed) -> list[int]:
        """Step regions to try for the changeable landing, the one in force first.

        From the paper's region, a crossover is tried only when the push is toward the
        stance side and that region's edge is what holds the landing back: the DCM the QP
        sees (now, plus the predicted virtual ZMP's part, (38)) is past the stance ankle
        toward its outside (CROSS_DCM), and the relaxed QP's landing is within 1 mm of
        ``min_lateral`` from the stance foot. A foot in the air that crosses keeps its
        region; the step after a crossover uncrosses the feet (the paper's region only).
        ``first``: the region in force (:meth:`_region_in_force`).
        """
        if not self.options.crossover or built.changeable is None:
            return [first]
        if first:
            if self.timing.phase_at(req.t).kind == "ss":
                return [first]  # a foot in the air keeps going around the stance foot
            return [first] + [r for r in (0, *self.options.crossover_regions) if r != first]
        if self._wants_crossing(req, built, relaxed):
            return [0, *self.options.crossover_regions]
        return [0]

    def _wants_crossing(self, req: Request, built: _Built, relaxed) -> bool:
        """Whether the paper's region is what stops the landing (see :meth:`_regions`)."""
        sol, mats = relaxed
        land = built.problem.landing
        if not sol.found or land is None:
            return False
        c, s = math.cos(land.stance_yaw), math.sin(land.stance_yaw)

        def across(point: np.ndarray) -> float:  # from the stance ankle, toward the landing side
            rel = np.asarray(point, float) - land.stance
            return land.side * (-s * rel[0] + c * rel[1])

        if across((req.left if land.side > 0 else req.right).xy) < 0.0:
            return False  # the feet are crossed: this step uncrosses them
        if across(np.asarray(req.xi, float) + built.problem.xi_p_virt) > CROSS_DCM:
            return False  # the DCM is not past the stance ankle
        landing = land.nominal + unpack(sol.z, built.problem, mats)[1]
        return across(landing) <= land.min_lateral + 1e-3

    def _search(self, req: Request, order: list, sole: Sole | None = None):
        """The first (clock, region) of ``order`` whose strict QP has a solution.

        ``sole``: built on these soles instead of ``options.sole`` (the fallback).

        Returns (found or None, candidates tried); found = (timing or None, region,
        built, solution, matrices); a clock None is the clock in force.
        """
        keep = self.timing
        try:
            for i, (tm, reg) in enumerate(order):
                self.timing = keep if tm is None else tm
                self._region, self._sole = reg, sole
                r = req._replace(timing=None, swing_box=req.swing_box if tm is None else
                                 self._box_for(req, tm))
                cand = self.build(r)
                sol, mats = self._solve(cand.problem, structure_key(cand.problem), None,
                                        cand.static_key)
                if sol.found:
                    return (tm, reg, cand, sol, mats), i + 1
        finally:  # the caches keep the candidates' builds: their keys carry them
            self.timing = keep
            self._region, self._sole = 0, None
        return None, len(order)

    def _box_for(self, req: Request, tm: Timing):
        """The landing box of the foot in the air if it were to land on clock ``tm``."""
        if req.swing_state is None:
            return req.swing_box
        p, v, a, t0, move_start, move_end, started, phase, rate = req.swing_state
        # the swing re-timed to land at the candidate's touch-down, as the walker's swing
        # would be (pushsim.sim.robot.swing.Swing.retime); a motion under way goes on
        t1 = tm.phase_at(req.t).t1
        m0 = started if started is not None else t0 + move_start * (t1 - t0)
        m1 = motion_end(t0, t1, move_end, warp(req.t, phase, rate, t1))
        return reachable_box(p, v, a, max(m1 - max(req.t, m0), 0.0), self.options.swing_limits)

    def _solve(self, prob: Problem, key: tuple, relax: float | None, static_key: tuple):
        backend = self._backend if relax is None else self._relaxed
        pkey = (key, relax)
        if pkey not in self._patterns and backend.needs_pattern:  # 1.7-3.6 ms a structure
            self._patterns[pkey] = structural_pattern(prob, relax, backend.relaxed_misses)
        if self._static[0] != static_key:
            self._static = (static_key, {})
        mkey = _matrix_key(prob) if relax is None and prob.degree >= 5 else None
        cached = self._mats.get(mkey) if mkey is not None else None
        if cached is not None and mkey is not None:  # same matrices: vectors only
            self._mats.move_to_end(mkey)
            mats = refresh(prob, cached[0], cached[1], self._static[1], cached[2])
        else:
            full = assemble(prob, relax, self._static[1], chain=False,
                            misses=backend.relaxed_misses)
            mats = reduce(full, prob)
            if mkey is not None:
                self._mats[mkey] = (start_columns(full, prob), mats, ~np.any(mats.A, axis=1))
                if len(self._mats) > MATRIX_CACHE:
                    self._mats.popitem(last=False)
        # A repeat gets its own solver, updated in its vectors only; a first sight updates the
        # structure's solver in its matrices (a setup per sight would cost more than it saves).
        skey = (pkey, mkey) if cached is not None else pkey
        if not mats.consistent:
            return Solution(False, None, "ZMP state outside its support region", 0, 0.0), mats
        x0 = self._guess(prob, pkey, mats) if backend.primal_guess else None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the status is returned and counted instead
            y0 = self._duals[1] if self._duals[0] == pkey else None  # same rows as 10 ms ago
            sol = backend.solve(mats, skey, self._patterns.get(pkey), x0,
                                same_matrices=cached is not None, y0=y0,
                                iter_limit=self.options.solve_iterations)
        self._spent += sol.iterations
        self._capped += sol.status == ITERATION_LIMIT
        if sol.found and sol.y is not None:
            self._duals = (pkey, sol.y)
        if sol.found and mats.expand is not None and relax is None:
            full = mats.expand[0] @ sol.z + mats.expand[1]
            self._prev = (self._t, np.array([pc.duration for pc in prob.pieces]), full,
                          prob.degree)
        return sol, mats

    def _guess(self, prob: Problem, pkey: tuple, mats) -> np.ndarray | None:
        """Primal warm start: the last solution mapped onto the new horizon, piece by piece.

        Piece boundaries are phase boundaries, so each new piece lies inside one piece
        of the last solution, unless it is new at the horizon's end. A piece inside an
        old one gets the old polynomial restricted to its window (exact, Bernstein
        subdivision): between re-plans the first piece loses 10 ms at its start, and
        at a phase change the horizon drops a piece. New pieces start as the constant
        at the old horizon's end; w_f is kept.
        """
        if self._prev is None or mats.expand is None or self._prev[3] != prob.degree:
            return None
        t_old, dur_old, full_old, _ = self._prev
        n1 = prob.degree + 1
        cut = self._t - t_old
        dur_now = [pc.duration for pc in prob.pieces]
        if len(dur_now) == len(dur_old) and 0.0 <= cut < dur_old[0] and \
                max((abs(a - b) for a, b in zip(dur_now[1:], dur_old[1:])), default=0.0) < 1e-9:
            # the common case: the same horizon, 10 ms shorter at its start
            full = full_old.copy()
            nc = len(dur_now) * n1
            sub = subdivision_cached(prob.degree, round(cut / dur_old[0], 12), 1.0)
            for axis in range(2):
                full[axis * nc:axis * nc + n1] = sub @ full_old[axis * nc:axis * nc + n1]
            return full[free_index(prob)]
        nc_old = len(dur_old) * n1
        ends_old = t_old + np.cumsum(dur_old)
        dur = [pc.duration for pc in prob.pieces]
        nc = len(dur) * n1
        full = np.zeros(2 * nc + n_wf(prob))
        tail_old = full_old[2 * nc_old:]
        n_tail = min(len(tail_old), len(full) - 2 * nc)  # w_f (and w_f2) kept
        full[2 * nc:2 * nc + n_tail] = tail_old[:n_tail]
        start = self._t
        for i, T in enumerate(dur):
            k = int(np.searchsorted(ends_old, start + 1e-9))
            for axis in range(2):
                old = full_old[axis * nc_old:(axis + 1) * nc_old].reshape(-1, n1)
                dst = slice(axis * nc + i * n1, axis * nc + (i + 1) * n1)
                if k < len(dur_old) and start + T <= ends_old[k] + 1e-9:
                    a0 = ends_old[k] - dur_old[k]
                    lo, hi = (start - a0) / dur_old[k], (start + T - a0) / dur_old[k]
                    if lo <= 1e-12 and hi >= 1.0 - 1e-12:
                        full[dst] = old[k]
                    else:
                        full[dst] = subdivision(prob.degree, max(lo, 0.0), min(hi, 1.0)) @ old[k]
                else:
                    full[dst] = old[-1, -1]
            start += T
        return full[free_index(prob)]


def _matrix_key(prob: Problem) -> tuple:
    """Everything the QP's matrices depend on (not its vectors): equal keys, equal A and P."""
    land = prob.landing
    return (prob.degree, prob.subdivisions, round(prob.omega, 12), prob.mu,
            tuple(round(pc.duration, 9) for pc in prob.pieces),
            tuple(pc.region.A.tobytes() for pc in prob.pieces),
            tuple(str(pc.shift) for pc in prob.pieces),
            tuple((pin.piece, pin.tau, pin.shift) for pin in prob.pins),
            tuple(np.round(prob.tail_shift, 12)),
            None if prob.second is None else (
                tuple(str(pc.shift2) for pc in prob.pieces),
                tuple(pin.shift2 for pin in prob.pins),
                tuple(np.round(np.zeros(2) if prob.tail_shift2 is None else prob.tail_shift2,
                               12)),
                round(prob.second.stance_yaw, 9), prob.second.side, prob.price2),
            None if land is None else (round(land.stance_yaw, 9), land.side, land.max_reach,
                                       land.min_lateral, land.region, land.clear_x,
                                       land.max_crossing, land.center),
            None if prob.legs is None else (prob.legs.reach, prob.legs.hip, tuple(
                (round(c.yaw, 9), c.side, c.pieces, c.moves) for c in prob.legs.checks)),
            leg_bounded(prob))


def _piece_shift(phase: Phase, shift, k: int, n: int):
    """Piece k of n of a phase: a double support's shift pair (g0, g1) split evenly."""
    if phase.kind == "ds" and isinstance(shift, tuple):
        g0, g1 = shift
        return (g0 + (g1 - g0) * k / n, g0 + (g1 - g0) * (k + 1) / n)
    return shift


def _moved(f: Footstep, delta: np.ndarray, delta2: np.ndarray, j: int | None) -> Footstep:
    """A nominal footstep after the change.

    From the changeable landing on by delta, from the one after it on by delta2 as well
    (zero without multi-step capture).
    """
    if j is None or f.step < j:
        return f
    d = delta + delta2 if f.step > j and delta2.any() else delta
    return f._replace(foot=Foot(f.foot.x + d[0], f.foot.y + d[1], f.foot.yaw))


def _dedupe(pins: list[Pin]) -> list[Pin]:
    out: list[Pin] = []
    for p in pins:
        if not any(q.piece == p.piece and q.tau == p.tau for q in out):
            out.append(p)
    return out


def _virtual_xi(virt: npt.ArrayLike, rate: float, horizon: float, omega: float) -> np.ndarray:
    """Input-dependent DCM (6) at the horizon end of the predicted virtual ZMP (38).

    Prediction: the virtual ZMP decays like the error DCM it stands in for,
    ``virt(s) = virt(0) exp(-rate s)``, so
    ``xi_virt = -omega/(omega + rate) (1 - exp(-(omega + rate) T)) virt(0)``.
    """
    k = omega + rate
    return -omega / k * (1.0 - math.exp(-k * horizon)) * np.asarray(virt, float)
