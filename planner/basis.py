"""Relative-time polynomial pieces (13): evaluation rows, smoothness H-bar (25), Bernstein map.

The paper parameterizes each ZMP piece by monomial coefficients ``w_j`` of the
relative time ``t' = (t - t_i) / T_i in [0, 1]``. Degree 9 monomials on [0, 1]
make a badly conditioned QP, so the solver works on Bernstein control points
``c`` with the exact change of variables ``w = M c`` (:func:`bernstein_to_monomial`);
every constraint and cost is still written in the paper's ``w`` and mapped
through ``M``. Bernstein control points also bound the piece: the polynomial
lies in the convex hull of its control points.
"""

from __future__ import annotations

import math
from functools import cache, lru_cache

import numpy as np
import numpy.typing as npt

from pushsim.planner import libm


def time_row(degree: int, tau: float, order: int = 0, duration: float = 1.0) -> np.ndarray:
    """Row r with ``d^order p / dt^order (tau) = r . w`` for one piece, tau = t' in [0, 1].

    Rows of (21)-(24): order 0 gives ``[1, t', ..., t'^n]``, order 1 and 2 the
    velocity and acceleration rows with their ``1/T`` and ``1/T^2`` factors.

    Args:
        degree: Polynomial degree n.
        tau: Relative time t'.
        order: Derivative order (0, 1, 2, ...).
        duration: Piece duration T [s].

    Returns:
        Array of shape (degree + 1,).
    """
    perms = _row_factors(degree, order)
    row = np.zeros(degree + 1)
    # perm(j, order) * tau**(j - order); the powers by libm's pow as Python's ** does
    # (pushsim.planner.libm)
    row[order:] = perms * np.array([tau ** k for k in range(degree + 1 - order)])
    return row / duration**order


@cache
def _row_factors(degree: int, order: int) -> np.ndarray:
    """perm(j, order) for j = order..degree, as floats (time_row)."""
    return np.array([float(math.perm(j, order)) for j in range(order, degree + 1)])


@cache
def h_bar(degree: int) -> np.ndarray:
    r"""H-bar of (25): ``int_0^1 (d^2/dt'^2 sum_j w_j t'^j)^2 dt' = w^T H-bar w``.

    :math:`\bar H_{r,c} = r(r-1)c(c-1)/(r+c-3)` for r, c >= 2, else 0. A piece of
    duration T contributes ``w^T H-bar w / T^3`` to the integral of the squared
    ZMP acceleration [m²/s³].
    """
    h = np.zeros((degree + 1, degree + 1))
    for r in range(2, degree + 1):
        for c in range(2, degree + 1):
            h[r, c] = r * (r - 1) * c * (c - 1) / (r + c - 3)
    h.setflags(write=False)
    return h


@cache
def bernstein_to_monomial(degree: int) -> np.ndarray:
    r"""M with ``w = M c``: Bernstein control points c -> monomial coefficients w on [0, 1].

    :math:`M_{jk} = \binom{n}{k}\binom{n-k}{j-k}(-1)^{j-k}` for j >= k.
    """
    n = degree
    m = np.zeros((n + 1, n + 1))
    for k in range(n + 1):
        for j in range(k, n + 1):
            m[j, k] = math.comb(n, k) * math.comb(n - k, j - k) * (-1) ** (j - k)
    m.setflags(write=False)
    return m


def evaluate(w: npt.ArrayLike, tau: npt.ArrayLike, order: int = 0,
             duration: float = 1.0) -> np.ndarray:
    """Evaluate one piece (monomial coefficients ``w``) or its derivative at relative times."""
    w = np.asarray(w, dtype=float)
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    rows = np.array([time_row(len(w) - 1, t, order, duration) for t in tau])
    return rows @ w


@cache
def _binomials(n: int) -> np.ndarray:
    out = np.array([[math.comb(i, j) for j in range(n + 1)] for i in range(n + 1)], float)
    out.setflags(write=False)
    return out


@lru_cache(maxsize=4096)
def subdivision_cached(degree: int, start: float, stop: float) -> np.ndarray:
    """:func:`subdivision`, memoized (re-plans cut pieces at recurring ratios); read-only."""
    out = subdivision(degree, start, stop)
    out.setflags(write=False)
    return out


def subdivision(degree: int, start: float, stop: float) -> np.ndarray:
    """B with ``c' = B c``: Bernstein control points of a piece restricted to [start, stop].

    The restriction ``q(s) = p(start + (stop - start) s)``, s in [0, 1], is again a
    polynomial of the same degree; its control points hug the curve more tightly
    than the piece's own, so support rows on them are less conservative while
    still holding between samples. Computed by two de Casteljau splits (at
    ``stop``, keeping the left part, then at ``start / stop``, keeping the right
    part): non-negative weights, exact zeros where a point does not depend on c_i.
    """
    n = degree
    cb = _binomials(n)
    k = np.arange(n + 1)[:, None]
    i = np.arange(n + 1)[None, :]
    if stop == 1.0:
        left = np.eye(n + 1)
        s = start
        up = i >= k
        comb = cb[(n - k).repeat(n + 1, 1), np.where(up, i - k, 0)]
        return np.where(up, comb * libm.power(s, np.where(up, i - k, 0))
                        * libm.power(1.0 - s, n - i), 0.0)
    low = i <= k  # left part of a split at ``stop``: c'_k = sum_i C(k,i) b^i (1-b)^(k-i) c_i
    left = np.where(low, cb * libm.power(stop, np.where(low, i, 0))
                    * libm.power(1.0 - stop, np.where(low, k - i, 0)), 0.0)
    s = start / stop if stop > 0 else 0.0
    up = i >= k  # right part of a split at s: c''_k = sum_i C(n-k, i-k) s^(i-k) (1-s)^(n-i) c'_i
    comb = cb[(n - k).repeat(n + 1, 1), np.where(up, i - k, 0)]
    right = np.where(up, comb * libm.power(s, np.where(up, i - k, 0))
                     * libm.power(1.0 - s, n - i), 0.0)
    return right @ left
