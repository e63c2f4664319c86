"""The simultaneous ZMP/footstep QP of section IV, eq. (35), assembled in the paper's terms.

Decision variables, in the paper's symbols: ``w`` — monomial coefficients of the
piecewise relative-time polynomial ZMP (13), per axis; ``w_f = [x+, y+, x-, y-] >= 0``
— the footstep change of the next landing, ``Delta x_foot = S w_f`` (28). The
solver sees Bernstein control points ``c`` with ``w = M c`` per piece (an exact
change of variables, :mod:`pushsim.planner.basis`); every row below is written for ``w``
and mapped through ``M``, except the support rows, which act on ``c`` directly
(control points inside the region keep the whole piece inside: no gaps between
samples).

Constraints: initial ZMP state (position, velocity, acceleration of the plan
in force); continuity (21)-(23); desired positions (24)/(34); the cyclic
criterion (15)/(31) with the virtual-ZMP term (38); support regions (20)/(32)/(33);
``w_f >= 0``; kinematic limits of the landing (linear, in the stance-foot frame).

Cost: ``w^T H w + mu/2 |w_f|^2 + epsilon 1^T w_f`` with H from (25).
What mu and epsilon trade against: H integrates the squared ZMP acceleration
[m²/s³]. By the l1 term, a footstep moves only once moving it saves more than
``epsilon`` of smoothness cost per metre of change — so small pushes change no
footstep at all; ``mu`` then prices large changes quadratically (mu = 1e3: a
0.1 m change costs 5 on top of the l1 part). Measured on the walking-in-place
horizon (tests/test_qp.py): with epsilon = 1e1 (the first guess) the
smoothness term alone pulls the landing 2 cm inward with no push at all, so the
default is epsilon = 1e3, with which no footstep moves below ~20 N·s.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Literal, NamedTuple

import numpy as np
import numpy.typing as npt

from pushsim.planner.basis import bernstein_to_monomial, h_bar, subdivision, time_row
from pushsim.planner.com import com_rows
from pushsim.planner.dcm import a_cyc
from pushsim.planner.support import HalfPlanes

Shift = float | Literal["ramp"] | tuple[float, float]
S = np.array([[1.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, -1.0]])  # (28): Delta = S w_f
P0_TOLERANCE = 1e-3  # [m] the ZMP now may be this far outside its region (solver accuracy,
#                     an unpolished plan) before the QP is declared inconsistent
W_F_ZERO = 1e-9  # [m] footstep-change components below this are the active bound w_f = 0


class Piece(NamedTuple):
    """One polynomial piece of the horizon.

    Attributes:
        duration: T_i [s].
        region: Support half-planes for the nominal footsteps.
        shift: How the region moves with the landing change Delta: 0 not at all,
            1 rigidly (32), "ramp" by t' * Delta over the piece (33); a pair
            (g0, g1) moves it by (g0 + (g1 - g0) t') Delta (the final DS/stand
            after a moved last step: (0, 0.5) and 0.5, the same approximation).
        shift2: The same for the second changeable landing's change Delta2 (multi-step
            capture, :attr:`Problem.second`).
    """

    duration: float
    region: HalfPlanes
    shift: Shift = 0.0
    shift2: Shift = 0.0


class Pin(NamedTuple):
    """Desired ZMP position (24), moved by ``shift * Delta + shift2 * Delta2`` (34).

    (1: on the moved foot; ``shift2`` for the second changeable landing, if any.)
    """

    piece: int
    tau: float
    point: np.ndarray
    shift: float = 0.0
    shift2: float = 0.0


class Landing(NamedTuple):
    """The next landing whose position may change, and its kinematic limits (stance frame).

    Attributes:
        nominal: Planned landing point [m] (world, 2-D).
        stance: Stance-foot point [m] (world, 2-D) and ``stance_yaw`` [rad].
        side: +1 if the landing foot is the left one, -1 for the right.
        max_reach: Circumradius of the step region's octagon [m], about the stance
            ankle moved ``center`` across toward the landing foot's side.
        min_lateral: Smallest lateral distance, no crossing [m].
        region: 0 — the paper's step region, on the landing foot's own side at least
            ``min_lateral`` across; +1 / -1 — a crossover step, the landing
            foot in front of / behind the stance foot by at least ``clear_x`` and on
            either side of it, at most ``max_crossing`` past the stance ankle.
        clear_x: Smallest distance along the stance foot [m] in a crossover region:
            both soles' lengths plus the clearance between them.
        max_crossing: Farthest a crossover landing goes past the stance ankle [m].
        center: How far across from the stance ankle the octagon's centre is [m]: 0 the
            paper's region; the hips' spacing for the kinematic region.
    """

    nominal: np.ndarray
    stance: np.ndarray
    stance_yaw: float
    side: float
    max_reach: float = 0.4
    min_lateral: float = 0.16
    region: int = 0
    clear_x: float = 0.25
    max_crossing: float = 0.12
    center: float = 0.0


class LegCheck(NamedTuple):
    """A foot kept within one leg's reach of its hip at one instant of the horizon.

    Attributes:
        point: The foot [m] (world, 2-D); the changeable landing's nominal point when
            ``moves``.
        yaw: The foot's heading [rad]: the octagon's axes.
        side: +1 the left foot, -1 the right: its hip is ``Legs.hip`` across from the CoM
            on that side.
        pieces: The instant is the end of the horizon's first ``pieces`` pieces.
        moves: The changeable landing: the point moves with Delta.
    """

    point: np.ndarray
    yaw: float
    side: float
    pieces: int
    moves: bool = False


class Legs(NamedTuple):
    """The legs' reach (beyond the paper; :mod:`pushsim.planner.com`).

    Each check keeps its foot within the octagon of circumradius ``reach`` about its hip at
    its instant, the hip over the CoM then and ``hip`` across. The planner checks the
    changeable landing at its touch-down: after a forward push the CoM still lags over the
    stance foot then, which a stance-frame step region cannot see; where the CoM is then
    is linear in the ZMP's coefficients, so the check is 8 rows of the QP. (The foot about
    to swing at its lift-off was tried as a second check and not kept: planner/README.md.)

    Attributes:
        reach: One leg's reach from under its hip [m].
        hip: A hip's distance across from the CoM [m].
        checks: The feet and instants.
    """

    reach: float
    hip: float
    checks: tuple[LegCheck, ...]


class Problem(NamedTuple):
    """Everything one re-plan needs; times relative to now.

    Attributes:
        omega: LIP natural frequency [1/s].
        degree: Polynomial degree n.
        pieces: The horizon.
        pins: Desired positions.
        p0: Initial ZMP position, velocity, acceleration, shape (3, 2).
        xi0: DCM now [m], (2,).
        xi_target: DCM required at the horizon end for the nominal tail [m], (2,).
        tail_shift: d xi_target / d Delta per axis (1 when later steps follow the landing).
        xi_p_virt: Input-dependent DCM of the predicted virtual ZMP at the end (38), (2,).
        landing: The changeable landing, or None (footsteps fixed).
        mu: l2 weight of (35).
        epsilon: l1 weight of (35).
        landing_box: (lo, hi) [m], world: where the changeable landing may be, when its
            foot is in the air (what the swing can still reach); None: anywhere the
            step limits allow.
        subdivisions: Sub-intervals of the first piece whose Bernstein control points
            carry its support rows (1: its own control points; more: tighter, which
            is where a push needs the ZMP at the sole's edge soon). Later pieces use
            their own control points: measured, subdividing them all doubles OSQP's
            iterations for a small gain.
        legs: The legs' reach (:class:`Legs`); None: not bounded.
        com_free: Per check of ``legs``, the CoM at its instant that no coefficient moves
            [m], (2,) (:func:`pushsim.planner.com.com_free`); None: no CoM was given, the
            reach is not bounded.
        second: The landing after ``landing``, changeable too (multi-step capture, beyond
            the paper): its own ``w_f2`` (4 more variables, priced by the same mu and
            epsilon), ``Delta2 = S w_f2`` on top of ``Delta``. Its step limits are
            relative to ``landing`` (its ``stance`` is that landing's nominal point, which
            ``Delta`` moves with it), so they act on ``w_f2`` alone. None: one landing.
        tail_shift2: d xi_target / d Delta2 per axis (with ``second``).
        price2: The second landing's mu and epsilon over the first's [-].
    """

    omega: float
    degree: int
    pieces: tuple[Piece, ...]
    pins: tuple[Pin, ...]
    p0: np.ndarray
    xi0: np.ndarray
    xi_target: np.ndarray
    tail_shift: np.ndarray
    xi_p_virt: np.ndarray
    landing: Landing | None
    mu: float = 1.0e3
    epsilon: float = 1.0e3
    subdivisions: int = 2
    landing_box: tuple[np.ndarray, np.ndarray] | None = None
    legs: Legs | None = None
    com_free: tuple[np.ndarray, ...] | None = None
    second: Landing | None = None
    tail_shift2: np.ndarray | None = None
    price2: float = 1.0


def _prices(problem: Problem) -> np.ndarray:
    """Each footstep-change variable's factor on mu and epsilon (35): 1, the second's price2."""
    if problem.second is None:
        return np.ones(4)
    return np.concatenate([np.ones(4), np.full(4, problem.price2)])


def n_wf(problem: Problem) -> int:
    """The QP's footstep-change variables: 4 per changeable landing (28)."""
    return 4 if problem.second is None else 8


class Matrices(NamedTuple):
    """QP ``min 1/2 z'Pz + q'z  s.t.  l <= A z <= u`` in solver variables z = [c_x, c_y, w_f].

    (``w_f`` is 8 variables with a second changeable landing: ``[w_f, w_f2]``.)
    """

    P: np.ndarray
    q: np.ndarray
    A: np.ndarray
    l: np.ndarray
    u: np.ndarray
    n_coef: int  # coefficients per axis (pieces * (degree + 1))
    n_eq_axis: int = 0  # equality rows per axis, the first 3 * pieces of them the chain (21)-(23)
    expand: tuple[np.ndarray, np.ndarray] | None = None  # z_full = E @ z + e (see reduce)
    consistent: bool = True  # False: a row without variables is violated (see reduce)
    n_chain: int = 0  # rows (21)-(23) per axis at the start of each axis' equalities


def structure_key(problem: Problem) -> tuple:
    """What fixes the sparsity pattern: degree, subdivisions, pins' places, edges per piece."""
    return (problem.degree, problem.subdivisions,
            tuple((pin.piece, pin.tau) for pin in problem.pins),
            tuple(len(pc.region.d) for pc in problem.pieces), leg_bounded(problem),
            n_wf(problem))


def leg_bounded(problem: Problem) -> bool:
    """Whether the QP has the legs' reach rows (:func:`_leg_rows`)."""
    return problem.legs is not None and problem.com_free is not None and \
        len(problem.legs.checks) > 0


LANDING_ROWS = 14  # octagon 8, across 2 (no crossing, or a crossover's), the swing's box 4


def _landing_rows(landing: Landing | None) -> tuple[np.ndarray, np.ndarray]:
    """Rows G (14, 4) and bounds h with ``G w_f <= h``: reach, region across, swing box.

    The octagon reach (8 rows, about the point ``landing.center`` across from the stance
    ankle); no crossing and not too wide (2), or for a crossover region clear of the
    stance sole along it and not too far across (2); and the rows of the swing's
    reachable box (4; bounds open here, set per re-plan by :func:`_box_bounds`). Every
    region has the same rows, so they share the QP's sparsity pattern.
    """
    g = np.zeros((LANDING_ROWS, 4))
    h = np.full(LANDING_ROWS, 1e6)
    if landing is None:
        return g, h
    c, s = math.cos(landing.stance_yaw), math.sin(landing.stance_yaw)
    rot_t = np.array([[c, s], [-s, c]])  # world -> stance frame
    rel0 = rot_t @ (landing.nominal - landing.stance)
    radius = landing.max_reach * math.cos(math.pi / 8)
    mid = np.array([0.0, landing.side * landing.center])  # the octagon's centre
    for k in range(8):
        n = np.array([math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)])
        g[k] = n @ rot_t @ S
        h[k] = radius - n @ (rel0 - mid)
    lat = np.array([0.0, -landing.side])  # -side * y_rel <= -min_lateral
    if landing.region == 0:
        g[8] = lat @ rot_t @ S
        h[8] = -landing.min_lateral - lat @ rel0
        g[9] = -g[8]  # and not absurdly wide
        h[9] = landing.max_reach + landing.center + lat @ rel0
    else:  # crossover: ahead of (+1) / behind (-1) the stance sole, at most max_crossing over
        along = np.array([-float(landing.region), 0.0])  # -region * x_rel <= -clear_x
        g[8] = along @ rot_t @ S
        h[8] = -landing.clear_x - along @ rel0
        g[9] = lat @ rot_t @ S  # -side * y_rel <= max_crossing
        h[9] = landing.max_crossing - lat @ rel0
    g[10:14] = np.vstack([S[0], -S[0], S[1], -S[1]])  # the landing point nominal + S w_f
    return g, h


def _box_bounds(problem: Problem, h_land: np.ndarray) -> np.ndarray:
    """``h_land`` with the swing's reachable box (``problem.landing_box``) in its last 4 rows."""
    box, land = problem.landing_box, problem.landing
    if box is None or land is None:
        return h_land
    lo, hi = (np.asarray(b, float) for b in box)
    h = h_land.copy()
    h[10:14] = [hi[0] - land.nominal[0], land.nominal[0] - lo[0],
                hi[1] - land.nominal[1], land.nominal[1] - lo[1]]
    return h


LEG_ROWS = 8  # per check: the octagon about the hip


def _leg_rows(problem: Problem, nz: int, nc: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows and bounds ``A z <= h`` of the legs' reach (:class:`Legs`), 8 per check.

    With ``c`` the CoM at the check's instant (:func:`pushsim.planner.com.com_rows`:
    ``c = free - omega sum_i R_i . w_i``, ``w_i = M c_i``) and the hip ``c + hip`` across,
    each of the octagon's 8 normals n (in the foot's axes): ``n . (point + [S w_f] - c -
    hip) <= reach cos(pi/8)``, ``S w_f`` for the changeable landing only.
    """
    legs = problem.legs
    assert legs is not None  # leg_bounded(problem)
    n1 = problem.degree + 1
    m_b = _constants(problem.degree, problem.subdivisions).M
    a = np.zeros((LEG_ROWS * len(legs.checks), nz))
    for j, chk in enumerate(legs.checks):
        durations = [pc.duration for pc in problem.pieces[:chk.pieces]]
        rows = com_rows(problem.degree, durations, problem.omega) @ m_b  # in c
        span = chk.pieces * n1  # the pieces before the instant, in order, per axis
        for k, n in enumerate(_leg_normals(chk.yaw)):
            r = j * LEG_ROWS + k
            for axis in range(2):
                a[r, axis * nc:axis * nc + span] = problem.omega * n[axis] * rows.ravel()
            if chk.moves:
                a[r, 2 * nc:2 * nc + 4] = n @ S
    return a, _leg_bounds(problem)


def _leg_normals(yaw: float) -> np.ndarray:
    """The octagon's 8 outward normals, in the world, for a foot at ``yaw``."""
    ang = yaw + np.arange(LEG_ROWS) * (math.pi / 4)
    return np.column_stack([np.cos(ang), np.sin(ang)])


def _leg_bounds(problem: Problem) -> np.ndarray:
    """The right-hand sides of :func:`_leg_rows` (they move with the state, not the rows)."""
    legs, free = problem.legs, problem.com_free
    assert legs is not None and free is not None
    out = []
    for chk, c_free in zip(legs.checks, free, strict=True):
        hip = np.array([-math.sin(chk.yaw), math.cos(chk.yaw)]) * (chk.side * legs.hip)
        out.append(legs.reach * math.cos(math.pi / 8) - _leg_normals(chk.yaw) @ (
            chk.point - hip - c_free))
    return np.concatenate(out)


class _Blocks(NamedTuple):
    """Structure-only blocks of one piece, in Bernstein control points (rows times M)."""

    M: np.ndarray  # Bernstein to monomial coefficients
    ends: dict[tuple[float, int], np.ndarray]  # (t' in {0, 1}, derivative order) -> row
    sub: np.ndarray  # the control points of each subdivision
    t_ctrl: np.ndarray  # t' of each subdivision's control points
    H: np.ndarray  # Hessian of the squared ZMP acceleration over t' in [0, 1] (25)


@cache
def _constants(degree: int, subdivisions: int) -> _Blocks:
    """Structure-only blocks, in Bernstein control points (rows times M)."""
    m_b = bernstein_to_monomial(degree)
    n1 = degree + 1
    ends = {(tau, order): time_row(degree, tau, order) @ m_b
            for tau in (0.0, 1.0) for order in range(3)}
    sub = np.vstack([subdivision(degree, s / subdivisions, (s + 1) / subdivisions)
                     for s in range(subdivisions)])
    t_ctrl = np.concatenate([(s + np.arange(n1) / degree) / subdivisions
                             for s in range(subdivisions)])  # t' of each control point
    return _Blocks(m_b, ends, sub, t_ctrl, m_b.T @ (2.0 * h_bar(degree)) @ m_b)


def _shift_pair(shift: Shift) -> tuple[float, float]:
    if shift == "ramp":
        return 0.0, 1.0
    if isinstance(shift, tuple):
        return float(shift[0]), float(shift[1])
    return float(shift), float(shift)


def _static_rows(problem: Problem, nz: int, nc: int) -> tuple:
    """Rows that do not depend on the piece durations: support (20), (32), (33), step limits."""
    deg = problem.degree
    n1 = deg + 1
    k = _constants(deg, problem.subdivisions)
    # Support (20), (32), (33) on the control points of each piece's sub-intervals.
    blocks, bounds = [], []
    for i, pc in enumerate(problem.pieces):
        kc = k if i == 0 else _constants(deg, 1)
        t_ctrl = kc.t_ctrl
        g0, g1 = _shift_pair(pc.shift)
        g = g0 + (g1 - g0) * t_ctrl  # region shift at each control point (linear in t')
        a_reg, d_reg = pc.region.A, pc.region.d
        m, n_ctrl = len(d_reg), len(t_ctrl)
        blk = np.zeros((m, n_ctrl, nz))
        blk[:, :, i * n1:(i + 1) * n1] = a_reg[:, 0, None, None] * kc.sub[None]
        blk[:, :, nc + i * n1:nc + (i + 1) * n1] = a_reg[:, 1, None, None] * kc.sub[None]
        blk[:, :, 2 * nc:2 * nc + 4] = -g[None, :, None] * (a_reg @ S)[:, None, :]
        if problem.second is not None:  # the same rows' shift by Delta2, on w_f2
            h0, h1 = _shift_pair(pc.shift2)
            h = h0 + (h1 - h0) * t_ctrl
            blk[:, :, 2 * nc + 4:2 * nc + 8] = -h[None, :, None] * (a_reg @ S)[:, None, :]
        blocks.append(blk.reshape(m * n_ctrl, nz))
        bounds.append(np.repeat(d_reg, n_ctrl))
    a_in = np.vstack(blocks)
    u_in = np.concatenate(bounds)
    nw = n_wf(problem)
    g_land, h_land = _landing_rows(problem.landing)
    a_land = np.zeros((len(h_land), nz))
    a_land[:, 2 * nc:2 * nc + 4] = g_land
    if problem.second is not None:  # relative to the first landing: on w_f2 alone
        g2, h2 = _landing_rows(problem.second)
        a2 = np.zeros((len(h2), nz))
        a2[:, 2 * nc + 4:2 * nc + 8] = g2
        a_land, h_land = np.vstack([a_land, a2]), np.concatenate([h_land, h2])
    a_wf = np.zeros((nw, nz))
    a_wf[:, 2 * nc:2 * nc + nw] = np.eye(nw)
    wf_max = 1e6 if problem.landing is not None else 0.0  # footsteps fixed: w_f = 0
    return a_in, u_in, a_land, h_land, a_wf, wf_max



def assemble(problem: Problem, relax: float | None = None, static: dict | None = None,
             chain: bool = True, misses: bool = True) -> Matrices:
    """Build the QP of (35) for one re-plan (dense; the pattern depends only on the structure).

    Args:
        problem: The re-plan.
        relax: None for the paper's QP. A weight rho [1/m²] turns the cyclic criterion
            (31) into the penalty ``rho |xi(t_e+1) - xi_target|²`` (the fallback when the
            QP is infeasible: the best recovery the support and step limits allow). The
            miss is two more variables s (x, y; metres of DCM at the horizon's end, after
            w_f): the criterion stays an equality, ``a z - decay s = b``, and rho s² is
            a diagonal cost. Put into P as ``rho |a z - b|² / decay²`` instead, the same
            penalty made P's condition number 3.5e14 (decay ~ 6e-3 over a 1.5-s horizon),
            and DAQP took 3109 iterations (141 ms) for one pushed re-plan that this form
            solves in 78 (0.6 ms), with a lower cost (planner/README.md).
        misses: False puts the relaxed penalty into P, as before: OSQP (ADMM) does not
            converge on the form with the misses (4000 iterations, at any scaling of s
            tried), and solves this one.
        static: A dict the caller keeps while regions, shifts and step limits stay the
            same (within a phase): the duration-independent rows are built once into it.
        chain: False leaves out the initial-state and continuity rows (21)-(23), for a
            caller that :func:`reduce` s them away anyway.
    """
    deg = problem.degree
    n1 = deg + 1
    n_p = len(problem.pieces)
    nc = n_p * n1
    folded = relax is not None and not misses  # the penalty in P, no miss variables
    n_slack = 0 if relax is None or folded else 2
    nw = n_wf(problem)
    nz = 2 * nc + nw + n_slack
    k = _constants(deg, problem.subdivisions)
    m_b = k.M
    durations = np.array([pc.duration for pc in problem.pieces])
    decay = math.exp(-problem.omega * float(durations.sum()))
    n_chain = 3 * n_p if chain else 0
    n_eq_axis = n_chain + len(problem.pins) + (not folded)
    a_eq = np.zeros((2 * n_eq_axis, nz))
    b_eq = np.zeros(2 * n_eq_axis)
    penalty = []  # the folded criterion's rows (a, b)
    cyc = a_cyc(deg, durations, problem.omega).reshape(n_p, n1) @ m_b  # (16) in c
    for axis in range(2):
        r0 = axis * n_eq_axis
        off = axis * nc
        row = r0
        for order in range(3 if chain else 0):  # initial ZMP state
            a_eq[r0 + order, off:off + n1] = k.ends[0.0, order] / durations[0] ** order
            b_eq[r0 + order] = problem.p0[order, axis]
            row += 1
        for i in range(1, n_p if chain else 0):  # continuity (21)-(23)
            for order in range(3):
                c0 = off + (i - 1) * n1
                a_eq[row, c0:c0 + n1] = k.ends[1.0, order] / durations[i - 1] ** order
                a_eq[row, c0 + n1:c0 + 2 * n1] = -k.ends[0.0, order] / durations[i] ** order
                row += 1
        for pin in problem.pins:  # desired positions (24), (34)
            c0 = off + pin.piece * n1
            a_eq[row, c0:c0 + n1] = (k.ends[pin.tau, 0] if pin.tau in (0.0, 1.0)
                                     else time_row(deg, pin.tau) @ m_b)
            a_eq[row, 2 * nc:2 * nc + 4] = -pin.shift * S[axis]
            if problem.second is not None:
                a_eq[row, 2 * nc + 4:2 * nc + 8] = -pin.shift2 * S[axis]
            b_eq[row] = pin.point[axis]
            row += 1
        # cyclic criterion (31) with (29) and (38); relaxed, less decay times the miss
        cyc_row = np.zeros(nz)
        cyc_row[off:off + nc] = cyc.ravel()
        cyc_row[2 * nc:2 * nc + 4] = -decay * problem.tail_shift[axis] * S[axis]
        if problem.second is not None:
            assert problem.tail_shift2 is not None  # set with second
            cyc_row[2 * nc + 4:2 * nc + 8] = -decay * problem.tail_shift2[axis] * S[axis]
        cyc_rhs = -problem.xi0[axis] + decay * problem.xi_target[axis] - problem.xi_p_virt[axis]
        if folded:
            penalty.append((cyc_row, cyc_rhs))
            continue
        if relax is not None:
            cyc_row[2 * nc + nw + axis] = -decay
        a_eq[row], b_eq[row] = cyc_row, cyc_rhs

    if static is None or "rows" not in static:
        rows = _static_rows(problem, 2 * nc + nw, nc)
        if static is not None:
            static["rows"] = rows
    else:
        rows = static["rows"]
    a_in, u_in, a_land, h_land, a_wf, wf_max = rows
    if n_slack:  # the misses appear in no inequality
        a_in, a_land, a_wf = (np.pad(m, ((0, 0), (0, n_slack))) for m in (a_in, a_land, a_wf))
    h_land = _box_bounds(problem, h_land)
    a_leg, h_leg = _leg_rows(problem, nz, nc) if leg_bounded(problem) else \
        (np.zeros((0, nz)), np.zeros(0))

    a = np.vstack([a_eq, a_in, a_land, a_wf, a_leg])
    lower = np.concatenate([b_eq, np.full(len(u_in) + len(h_land), -np.inf), np.zeros(nw),
                            np.full(len(h_leg), -np.inf)])
    upper = np.concatenate([b_eq, u_in, h_land, np.full(nw, wf_max), h_leg])

    p = np.zeros((nz, nz))
    for axis in range(2):
        for i, T in enumerate(durations):
            c0 = axis * nc + i * n1
            p[c0:c0 + n1, c0:c0 + n1] = k.H / T**3
    p[2 * nc:2 * nc + nw, 2 * nc:2 * nc + nw] = problem.mu * np.diag(_prices(problem))
    q = np.zeros(nz)
    q[2 * nc:2 * nc + nw] = problem.epsilon * _prices(problem)
    if relax is not None and not folded:  # rho |s|², s in metres of DCM at the horizon's end
        p[2 * nc + nw:, 2 * nc + nw:] = 2.0 * relax * np.eye(2)
    weight = 2.0 * relax / decay**2 if relax is not None else 0.0
    for a_row, rhs in penalty:  # rho |(a z - b) / decay|², the same in P
        p += weight * np.outer(a_row, a_row)
        q -= weight * rhs * a_row
    return Matrices(p, q, a, lower, upper, nc, n_eq_axis, n_chain=n_chain)


def free_index(problem: Problem) -> np.ndarray:
    """Indices of the variables :func:`reduce` keeps: all but 3 control points per piece."""
    return _free_index(problem.degree, len(problem.pieces), n_wf(problem))


@cache
def _free_index(degree: int, n_pieces: int, nw: int = 4) -> np.ndarray:
    n1 = degree + 1
    nc = n_pieces * n1
    dep = [axis * nc + i * n1 + j for axis in range(2) for i in range(n_pieces)
           for j in range(3)]
    out = np.setdiff1d(np.arange(2 * nc + nw), dep)
    out.setflags(write=False)
    return out


@cache
def _kept_rows(n_rows: int, n_eq_axis: int, n_chain: int) -> np.ndarray:
    chain = [axis * n_eq_axis + r for axis in range(2) for r in range(n_chain)]
    out = np.setdiff1d(np.arange(n_rows), chain)
    out.setflags(write=False)
    return out


def _chain_map_loop(problem: Problem, free_ax: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(E, e) of :func:`reduce` for one axis by forward substitution (any degree >= 3)."""
    n = problem.degree
    n1 = n + 1
    nc = len(problem.pieces) * n1
    e_ax = np.zeros((nc, len(free_ax)))  # c_axis = e_ax @ y_axis + e0[:, axis]
    e_ax[free_ax, np.arange(len(free_ax))] = 1.0
    e0 = np.zeros((nc, 2))
    k2n = 1.0 / (n * (n - 1))
    for i, pc in enumerate(problem.pieces):
        c, T = i * n1, pc.duration
        if i == 0:
            pos_r = vel_r = acc_r = np.zeros(len(free_ax))
            pos_c, vel_c, acc_c = problem.p0
        else:
            q0, T0 = c - n1 + n, problem.pieces[i - 1].duration
            r2, r1, r0 = e_ax[q0 - 2], e_ax[q0 - 1], e_ax[q0]
            c2, c1, c0 = e0[q0 - 2], e0[q0 - 1], e0[q0]
            pos_r, pos_c = r0, c0
            vel_r, vel_c = n * (r0 - r1) / T0, n * (c0 - c1) / T0
            acc_r = n * (n - 1) * (r0 - 2 * r1 + r2) / T0**2
            acc_c = n * (n - 1) * (c0 - 2 * c1 + c2) / T0**2
        e_ax[c], e0[c] = pos_r, pos_c
        e_ax[c + 1], e0[c + 1] = pos_r + vel_r * (T / n), pos_c + vel_c * (T / n)
        e_ax[c + 2] = acc_r * (T * T * k2n) + 2 * e_ax[c + 1] - e_ax[c]
        e0[c + 2] = acc_c * (T * T * k2n) + 2 * e0[c + 1] - e0[c]
    return e_ax, e0


@cache
def _chain_base(degree: int, n_pieces: int) -> tuple[np.ndarray, np.ndarray]:
    n1 = degree + 1
    nc = n_pieces * n1
    free_ax = _free_index(degree, n_pieces)[: nc - 3 * n_pieces]
    base = np.zeros((nc, len(free_ax)))
    base[free_ax, np.arange(len(free_ax))] = 1.0
    col = {int(v): k for k, v in enumerate(free_ax)}
    last3 = np.array([[col[i * n1 + degree - 2], col[i * n1 + degree - 1], col[i * n1 + degree]]
                      for i in range(n_pieces - 1)], dtype=int).reshape(-1, 3)
    base.setflags(write=False)
    return base, last3


def _chain_map_direct(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """(E, e) of :func:`reduce` in closed form, for degree >= 5.

    Then the last three control points of a piece are free. With r = T_i / T_(i-1),
    the next piece starts at
    ``c_0 = c_n``, ``c_1 = (1 + r) c_n - r c_(n-1)``,
    ``c_2 = (1 + r)² c_n - 2 r (1 + r) c_(n-1) + r² c_(n-2)``.
    """
    n = problem.degree
    n1 = n + 1
    base, last3 = _chain_base(n, len(problem.pieces))
    e_ax = base.copy()
    durations = [pc.duration for pc in problem.pieces]
    for i in range(1, len(durations)):
        r = durations[i] / durations[i - 1]
        a, b, c = last3[i - 1]
        row = i * n1
        e_ax[row, c] = 1.0
        e_ax[row + 1, b], e_ax[row + 1, c] = -r, 1.0 + r
        e_ax[row + 2, a], e_ax[row + 2, b], e_ax[row + 2, c] = r * r, -2.0 * r * (1.0 + r), \
            (1.0 + r) ** 2
    e0 = np.zeros((len(e_ax), 2))
    T = durations[0]
    p, v, acc = problem.p0
    e0[0] = p
    e0[1] = p + v * (T / n)
    e0[2] = acc * (T * T / (n * (n - 1))) + 2.0 * e0[1] - e0[0]
    return e_ax, e0


def reduce(mats: Matrices, problem: Problem) -> Matrices:
    """Eliminate the initial-state and continuity rows (21)-(23) exactly.

    In Bernstein form those rows fix the first three control points of every piece
    from the end state (position, velocity, acceleration) of the piece before, or
    from the initial ZMP state: ``c_0 = p``, ``c_1 = c_0 + v T / n``,
    ``c_2 = a T² / (n (n-1)) + 2 c_1 - c_0``. So ``z = E y + e`` with y the other
    control points and w_f, and the QP in y keeps only the pins and the cyclic
    criterion as equalities: same optimum, same constraints, but ADMM (OSQP) no
    longer balances three equalities per junction. Rows left with no variable
    (the first control points of the first piece) are kept as the harmless
    ``l <= 0 <= u`` (a fixed sparsity pattern needs them); see the comment there.
    """
    n = problem.degree
    n1 = n + 1
    n_p = len(problem.pieces)
    nc = n_p * n1
    free_ax = free_index(problem)[: (nc - 3 * n_p)]  # one axis; x and y share the map
    if n >= 5:
        e_ax, e0 = _chain_map_direct(problem)
    else:
        e_ax, e0 = _chain_map_loop(problem, free_ax)
    nf = len(free_ax)
    n_tail = len(mats.q) - 2 * nc  # w_f, and the relaxed QP's misses
    e_mat = np.zeros((2 * nc + n_tail, 2 * nf + n_tail))
    e_mat[:nc, :nf] = e_ax
    e_mat[nc:2 * nc, nf:2 * nf] = e_ax
    e_mat[2 * nc:, 2 * nf:] = np.eye(n_tail)
    e_vec = np.concatenate([e0[:, 0], e0[:, 1], np.zeros(n_tail)])
    keep = _kept_rows(len(mats.l), mats.n_eq_axis, mats.n_chain)
    a_k = mats.A[keep] if mats.n_chain else mats.A
    a_red = np.empty((len(a_k), 2 * nf + n_tail))
    np.matmul(a_k[:, :nc], e_ax, out=a_red[:, :nf])
    np.matmul(a_k[:, nc:2 * nc], e_ax, out=a_red[:, nf:2 * nf])
    a_red[:, 2 * nf:] = a_k[:, 2 * nc:]
    shift = a_k @ e_vec
    lower, upper = mats.l[keep] - shift, mats.u[keep] - shift  # copies
    # Rows left without a variable bound the first control points of the first piece,
    # which the ZMP state now fixes. The Bernstein hull is sufficient, not necessary:
    # a fast-moving ZMP can put c_1, c_2 outside while the curve stays inside. Only
    # the ZMP position itself must be in the region (else: ``consistent`` is False).
    empty = ~np.any(a_red, axis=1)
    lower[empty] = np.minimum(lower[empty], 0.0)
    upper[empty] = np.maximum(upper[empty], 0.0)
    first = problem.pieces[0]
    consistent = _shift_pair(first.shift)[0] != 0.0 or _shift_pair(first.shift2)[0] != 0.0 \
        or float(first.region.violation(problem.p0[0])[0]) <= P0_TOLERANCE
    if np.any(mats.P[:nc, nc:]):  # a penalty folded into P couples everything
        p_red = e_mat.T @ mats.P @ e_mat
    else:  # block diagonal
        p_red = np.zeros((2 * nf + n_tail, 2 * nf + n_tail))
        p_red[:nf, :nf] = e_ax.T @ mats.P[:nc, :nc] @ e_ax
        p_red[nf:2 * nf, nf:2 * nf] = e_ax.T @ mats.P[nc:2 * nc, nc:2 * nc] @ e_ax
        p_red[2 * nf:, 2 * nf:] = mats.P[2 * nc:, 2 * nc:]
    return Matrices(P=p_red, q=e_mat.T @ (mats.q + mats.P @ e_vec),
                    A=a_red, l=lower, u=upper, n_coef=mats.n_coef,
                    n_eq_axis=mats.n_eq_axis - mats.n_chain, expand=(e_mat, e_vec),
                    consistent=consistent)


def unpack(z: npt.ArrayLike, problem: Problem, mats: Matrices | None = None
           ) -> tuple[np.ndarray, np.ndarray]:
    """Solver vector -> (w of shape (2, pieces, degree+1), Delta of shape (2,)).

    Pass the (reduced) ``mats`` the solver saw to map its variables back first.
    """
    z = _expanded(z, mats)
    n1 = problem.degree + 1
    n_p = len(problem.pieces)
    c = z[: 2 * n_p * n1].reshape(2, n_p, n1)
    w = c @ bernstein_to_monomial(problem.degree).T
    return w, _change(z, 2 * n_p * n1)  # (a relaxed QP's misses follow w_f)


def unpack_second(z: npt.ArrayLike, problem: Problem, mats: Matrices | None = None
                  ) -> np.ndarray:
    """Solver vector -> Delta2 (2,), the second changeable landing's own change.

    Zeros without one; that landing moves by Delta + Delta2.
    """
    if problem.second is None:
        return np.zeros(2)
    return _change(_expanded(z, mats), 2 * len(problem.pieces) * (problem.degree + 1) + 4)


def _expanded(z: npt.ArrayLike, mats: Matrices | None) -> np.ndarray:
    """The solver's vector in the full variables (``mats.expand``, :func:`reduce`)."""
    z = np.asarray(z)
    if mats is not None and mats.expand is not None:
        z = mats.expand[0] @ z + mats.expand[1]
    return z


def _change(z: np.ndarray, start: int) -> np.ndarray:
    """A landing's change ``S w_f`` (28) from the 4 variables at ``start``."""
    w_f = z[start:start + 4].copy()
    w_f[w_f < W_F_ZERO] = 0.0  # bound w_f >= 0 active to solver precision: exactly zero
    return S @ w_f


def structural_pattern(problem: Problem, relax: float | None = None, misses: bool = True
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Masks of every entry of P (upper triangle) and A that can be non-zero for this structure.

    Computed from a probe problem of the same structure in which every optional
    term is active (random regions and durations, shifted pins and regions, a
    landing), so that OSQP can be set up once and then only updated.
    """
    rng = np.random.default_rng(0)
    probe = problem._replace(
        pieces=tuple(pc._replace(duration=rng.uniform(0.2, 0.6),
                                 region=HalfPlanes(rng.uniform(0.5, 1.0, pc.region.A.shape),
                                                   np.ones(len(pc.region.d))),
                                 shift=(rng.uniform(0.1, 0.4), rng.uniform(0.6, 0.9)),
                                 shift2=(rng.uniform(0.1, 0.4), rng.uniform(0.6, 0.9))
                                 if problem.second is not None else 0.0)
                     for pc in problem.pieces),
        pins=tuple(pin._replace(shift=1.0, shift2=1.0 if problem.second is not None else 0.0)
                   for pin in problem.pins),
        tail_shift=np.ones(2),
        tail_shift2=np.ones(2) if problem.second is not None else None,
        landing=Landing(np.array([0.0, 0.2]), np.zeros(2), 0.1, 1.0),
        second=None if problem.second is None else
        Landing(np.array([0.3, 0.0]), np.array([0.0, 0.2]), 0.1, -1.0),
    )
    mats = reduce(assemble(probe, relax, misses=misses), probe)
    return np.triu(mats.P) != 0, mats.A != 0


class StartColumns(NamedTuple):
    """What :func:`refresh` reads of a full assembly: the columns of piece 0's start.

    ``A`` and ``P``: those 6 columns (x and y: the start's first three Bernstein
    coefficients, the only ones the initial ZMP state fixes); kept in place of the whole
    assembly by the planner's matrix cache, a twentieth of its size.
    """

    A: np.ndarray
    P: np.ndarray
    n_eq_axis: int


def _start_cols(problem: Problem) -> np.ndarray:
    nc = len(problem.pieces) * (problem.degree + 1)
    return np.array([0, 1, 2, nc, nc + 1, nc + 2])


def start_columns(full: Matrices, problem: Problem) -> StartColumns:
    """The part of ``full`` (:func:`assemble` of ``problem``) that :func:`refresh` reads."""
    cols = _start_cols(problem)
    return StartColumns(full.A[:, cols], full.P[:, cols], full.n_eq_axis)


def refresh(problem: Problem, full: StartColumns, red: Matrices, static: dict,
            empty: np.ndarray) -> Matrices:
    """The reduced QP of ``problem`` when only its vectors differ from the cached one.

    Within steady walking a re-plan at the same offset into a phase has the same
    matrices as one a step earlier (same durations, region normals, shifts, pins
    and step-limit directions): only the right-hand sides move — region offsets,
    pins, the DCM, the initial ZMP state. This recomputes just those, for the
    solver to update its vectors without refactoring (see planner.planner).
    Paper's QP only (no relaxation), degree >= 5. ``full``: :func:`start_columns` of the
    cached problem's assembly; ``empty``: the rows of ``red.A`` without a variable (see
    :func:`reduce`).
    """
    n = problem.degree
    n1 = n + 1
    n_p = len(problem.pieces)
    nc = n_p * n1
    nw = n_wf(problem)
    durations = [pc.duration for pc in problem.pieces]
    decay = math.exp(-problem.omega * float(sum(durations)))
    if "bounds" not in static:  # pins and region offsets: fixed within a phase
        b_eq = np.zeros(2 * full.n_eq_axis)
        for axis in range(2):
            for i, pin in enumerate(problem.pins):
                b_eq[axis * full.n_eq_axis + i] = pin.point[axis]
        if "rows" not in static:
            static["rows"] = _static_rows(problem, 2 * nc + nw, nc)
        _, u_in, _, h_land, _, wf_max = static["rows"]
        legs = problem.legs if leg_bounded(problem) else None
        n_leg = 0 if legs is None else LEG_ROWS * len(legs.checks)
        static["bounds"] = (
            np.concatenate([b_eq, np.full(len(u_in) + len(h_land), -np.inf), np.zeros(nw),
                            np.full(n_leg, -np.inf)]),
            np.concatenate([b_eq, u_in, h_land, np.full(nw, wf_max), np.zeros(n_leg)]))
    lower, upper = (b.copy() for b in static["bounds"])
    u_in, h_land = static["rows"][1], static["rows"][3]
    first_land = 2 * full.n_eq_axis + len(u_in)
    upper[first_land:first_land + len(h_land)] = _box_bounds(problem, h_land)
    if leg_bounded(problem):  # the CoM's free part moves with the state: the bounds
        h_leg = _leg_bounds(problem)
        upper[len(upper) - len(h_leg):] = h_leg
    for axis in range(2):  # the cyclic criterion's right-hand side (31), (38)
        row = axis * full.n_eq_axis + len(problem.pins)
        lower[row] = upper[row] = -problem.xi0[axis] + decay * problem.xi_target[axis] \
            - problem.xi_p_virt[axis]
    e_vec = np.zeros(2 * nc + nw)
    T = durations[0]
    p, v, acc = problem.p0
    c1 = p + v * (T / n)
    c2 = acc * (T * T / (n * (n - 1))) + 2.0 * c1 - p
    cols = _start_cols(problem)  # the only non-zeros of e: piece 0's start
    vals = np.array([p[0], c1[0], c2[0], p[1], c1[1], c2[1]])
    e_vec[cols] = vals
    shift = full.A @ vals
    lo, up = lower - shift, upper - shift
    lo[empty] = np.minimum(lo[empty], 0.0)
    up[empty] = np.maximum(up[empty], 0.0)
    q = np.zeros(2 * nc + nw)
    q[2 * nc:] = problem.epsilon * _prices(problem)
    assert red.expand is not None  # reduce() always sets it
    e_mat = red.expand[0]
    first = problem.pieces[0]
    consistent = _shift_pair(first.shift)[0] != 0.0 or _shift_pair(first.shift2)[0] != 0.0 \
        or float(first.region.violation(problem.p0[0])[0]) <= P0_TOLERANCE
    return red._replace(q=e_mat.T @ (q + full.P @ vals), l=lo, u=up,
                        expand=(e_mat, e_vec),
                        consistent=consistent)
