"""The simultaneous ZMP/footstep QP of section IV, eq. (35), assembled in the paper's terms.

Decision variables, in the paper's symbols: ``w`` — monomial coefficients of the
piecewise relative-time polynomial ZMP (13), per axis; ``w_f = [x+, y+, x-, y-] >= 0``
— the footstep change of the next landing, ``Delta x_foot = S w_f`` (28). The
solver sees Bernstein control points ``c`` with ``w = M c`` per piece (an exact
change of variables, :mod:`planner.basis`); every row below is written for ``w``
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
horizon (tests/test_qp.py): with epsilon = 1e1 (DESIGN.md's first guess) the
smoothness term alone pulls the landing 2 cm inward with no push at all, so the
default is epsilon = 1e3, with which no footstep moves below ~20 N·s.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np
import numpy.typing as npt

from planner.basis import bernstein_to_monomial, h_bar, time_row
from planner.dcm import a_cyc
from planner.support import HalfPlanes

S = np.array([[1.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, -1.0]])  # (28): Delta = S w_f
W_F_ZERO = 1e-9  # [m] footstep-change components below this are the active bound w_f = 0
MAX_EDGES = 8  # support rows per control point, padded so the sparsity pattern never changes


class Piece(NamedTuple):
    """One polynomial piece of the horizon.

    Attributes:
        duration: T_i [s].
        region: Support half-planes for the nominal footsteps.
        shift: How the region moves with the landing change Delta: 0 not at all,
            1 rigidly (32), "ramp" by t' * Delta over the piece (33).
    """

    duration: float
    region: HalfPlanes
    shift: float | Literal["ramp"] = 0.0


class Pin(NamedTuple):
    """Desired ZMP position (24), moved by Delta if ``shifted`` (34)."""

    piece: int
    tau: float
    point: np.ndarray
    shifted: bool = False


class Landing(NamedTuple):
    """The next landing whose position may change, and its kinematic limits (stance frame).

    Attributes:
        nominal: Planned landing point [m] (world, 2-D).
        stance: Stance-foot point [m] (world, 2-D) and ``stance_yaw`` [rad].
        side: +1 if the landing foot is the left one, -1 for the right.
        max_reach: Largest distance landing-stance [m] (inscribed octagon).
        min_lateral: Smallest lateral distance, no crossing [m].
    """

    nominal: np.ndarray
    stance: np.ndarray
    stance_yaw: float
    side: float
    max_reach: float = 0.4
    min_lateral: float = 0.16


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


class Matrices(NamedTuple):
    """QP ``min 1/2 z'Pz + q'z  s.t.  l <= A z <= u`` in solver variables z = [c_x, c_y, w_f]."""

    P: np.ndarray
    q: np.ndarray
    A: np.ndarray
    l: np.ndarray
    u: np.ndarray
    n_coef: int  # coefficients per axis (pieces * (degree + 1))


def structure_key(problem: Problem) -> tuple[int, int, int]:
    """What fixes the sparsity pattern: pieces, degree, number of pins."""
    return (len(problem.pieces), problem.degree, len(problem.pins))


def _landing_rows(landing: Landing | None) -> tuple[np.ndarray, np.ndarray]:
    """Rows G (10, 4) and bounds h with ``G w_f <= h``: octagon reach and no-crossing."""
    g = np.zeros((10, 4))
    h = np.full(10, 1e6)
    if landing is None:
        return g, h
    c, s = math.cos(landing.stance_yaw), math.sin(landing.stance_yaw)
    rot_t = np.array([[c, s], [-s, c]])  # world -> stance frame
    rel0 = rot_t @ (landing.nominal - landing.stance)
    radius = landing.max_reach * math.cos(math.pi / 8)
    for k in range(8):
        n = np.array([math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)])
        g[k] = n @ rot_t @ S
        h[k] = radius - n @ rel0
    lat = np.array([0.0, -landing.side])  # -side * y_rel <= -min_lateral
    g[8] = lat @ rot_t @ S
    h[8] = -landing.min_lateral - lat @ rel0
    g[9] = -g[8]  # and not absurdly wide
    h[9] = landing.max_reach + lat @ rel0
    return g, h


def assemble(problem: Problem) -> Matrices:
    """Build the QP of (35) for one re-plan (dense; the pattern depends only on the structure)."""
    n1 = problem.degree + 1
    n_p = len(problem.pieces)
    nc = n_p * n1
    nz = 2 * nc + 4
    m_b = bernstein_to_monomial(problem.degree)
    big_m = np.kron(np.eye(2 * n_p), m_b)  # w = big_m @ c for both axes
    durations = np.array([pc.duration for pc in problem.pieces])
    t_end = float(durations.sum())
    decay = math.exp(-problem.omega * t_end)

    def w_cols(axis: int, piece: int) -> slice:
        return slice(axis * nc + piece * n1, axis * nc + (piece + 1) * n1)

    eq_rows, eq_rhs = [], []  # rows over [w_x, w_y, w_f]

    def eq(row: np.ndarray, rhs: float) -> None:
        eq_rows.append(row)
        eq_rhs.append(rhs)

    for axis in range(2):
        for order in range(3):  # initial ZMP state
            r = np.zeros(nz)
            r[w_cols(axis, 0)] = time_row(problem.degree, 0.0, order, durations[0])
            eq(r, problem.p0[order, axis])
        for i in range(1, n_p):  # continuity (21)-(23)
            for order in range(3):
                r = np.zeros(nz)
                r[w_cols(axis, i - 1)] = time_row(problem.degree, 1.0, order, durations[i - 1])
                r[w_cols(axis, i)] = -time_row(problem.degree, 0.0, order, durations[i])
                eq(r, 0.0)
        for pin in problem.pins:  # desired positions (24), (34)
            r = np.zeros(nz)
            r[w_cols(axis, pin.piece)] = time_row(problem.degree, pin.tau)
            if pin.shifted:
                r[2 * nc:] = -S[axis]
            eq(r, float(pin.point[axis]))
        r = np.zeros(nz)  # cyclic criterion (31) with (29) and (38)
        r[axis * nc:(axis + 1) * nc] = a_cyc(problem.degree, durations, problem.omega)
        r[2 * nc:] = -decay * problem.tail_shift[axis] * S[axis]
        eq(r, -problem.xi0[axis] + decay * problem.xi_target[axis] - problem.xi_p_virt[axis])

    a_eq = np.array(eq_rows)
    a_eq[:, : 2 * nc] = a_eq[:, : 2 * nc] @ big_m  # to solver variables c
    b_eq = np.array(eq_rhs)

    # Support (20), (32), (33) on control points, padded to MAX_EDGES rows each.
    a_in = np.zeros((nc * MAX_EDGES, nz))
    u_in = np.full(nc * MAX_EDGES, 1e6)
    for i, pc in enumerate(problem.pieces):
        m = len(pc.region.d)
        if m > MAX_EDGES:
            raise ValueError(f"support region of piece {i} has {m} edges (max {MAX_EDGES})")
        for k in range(n1):
            g = k / problem.degree if pc.shift == "ramp" else float(pc.shift)
            for e in range(m):
                row = (i * n1 + k) * MAX_EDGES + e
                a = pc.region.A[e]
                a_in[row, i * n1 + k] = a[0]
                a_in[row, nc + i * n1 + k] = a[1]
                a_in[row, 2 * nc:] = -g * (a @ S)
                u_in[row] = pc.region.d[e]
    g_land, h_land = _landing_rows(problem.landing)
    a_land = np.zeros((len(h_land), nz))
    a_land[:, 2 * nc:] = g_land
    a_wf = np.zeros((4, nz))
    a_wf[:, 2 * nc:] = np.eye(4)
    wf_max = 1e6 if problem.landing is not None else 0.0  # footsteps fixed: w_f = 0

    a = np.vstack([a_eq, a_in, a_land, a_wf])
    lower = np.concatenate([b_eq, np.full(len(u_in) + len(h_land), -np.inf), np.zeros(4)])
    upper = np.concatenate([b_eq, u_in, h_land, np.full(4, wf_max)])

    p = np.zeros((nz, nz))
    for axis in range(2):
        for i, T in enumerate(durations):
            block = m_b.T @ (2.0 * h_bar(problem.degree) / T**3) @ m_b
            cols = w_cols(axis, i)
            p[cols, cols] = block
    p[2 * nc:, 2 * nc:] = problem.mu * np.eye(4)
    q = np.zeros(nz)
    q[2 * nc:] = problem.epsilon
    return Matrices(p, q, a, lower, upper, nc)


def unpack(z: npt.ArrayLike, problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """Solver vector -> (w of shape (2, pieces, degree+1), Delta of shape (2,))."""
    z = np.asarray(z)
    n1 = problem.degree + 1
    n_p = len(problem.pieces)
    c = z[: 2 * n_p * n1].reshape(2, n_p, n1)
    w = c @ bernstein_to_monomial(problem.degree).T
    w_f = z[2 * n_p * n1:].copy()
    w_f[w_f < W_F_ZERO] = 0.0  # bound w_f >= 0 active to solver precision: exactly zero
    return w, S @ w_f


def structural_pattern(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """Masks of every entry of P (upper triangle) and A that can be non-zero for this structure.

    Computed by assembling a probe problem of the same structure in which every
    optional term is active (full regions, shifted pins and regions, a landing), so
    that OSQP can be set up once and then only updated.
    """
    rng = np.random.default_rng(0)
    full = HalfPlanes(rng.uniform(0.5, 1.0, (MAX_EDGES, 2)), np.ones(MAX_EDGES))
    probe = problem._replace(
        pieces=tuple(pc._replace(region=full, shift=0.5) for pc in problem.pieces),
        pins=tuple(pin._replace(shifted=True) for pin in problem.pins),
        tail_shift=np.ones(2),
        landing=Landing(np.array([0.0, 0.2]), np.zeros(2), 0.1, 1.0),
    )
    mats = assemble(probe)
    return np.triu(mats.P) != 0, mats.A != 0
