"""Analytical DCM of the LIP for polynomial ZMP inputs (paper section III, eqs. 6-14).

Symbols follow the paper: ``omega`` = sqrt(g/h), ``xi`` the DCM (v = 0.5, the
capture point, xi = x + xdot/omega), ``p`` the ZMP, ``w`` polynomial
coefficients. With the input-dependent DCM

    xi_p(t) = -omega * integral_0^t exp(-omega s) p(s) ds              (6), (7)

the DCM is ``xi(t) = exp(omega t) (xi(0) + xi_p(t))``.

Numerics: the paper's closed form (9) subtracts two terms of size
``j! omega^-j`` to get a result of size ``omega t^(j+1) / (j+1)``; for degree 9
and ``omega t < j`` that cancellation loses most digits. :func:`xi_mon` evaluates
the same exact quantity through the regularized incomplete gamma function,
``-omega * integral_0^t exp(-omega s) s^j ds = -j! omega^-j P(j+1, omega t)``,
which is accurate to machine precision everywhere; :func:`xi_mon_eq9` is (9)
verbatim, kept for reference and tested against it where (9) is well
conditioned.
"""

from __future__ import annotations

import math
from functools import cache, lru_cache

import numpy as np
import numpy.typing as npt
from scipy.special import gammainc

from pushsim.planner import libm

MAX_DEGREE = 9  # the Z-transform table below goes to degree 9 (the paper's choice)
_FACT = np.array([math.factorial(k) for k in range(MAX_DEGREE + 1)], dtype=float)


def xi_mon_eq9(j: int, t: float, omega: float) -> float:
    r"""Input-dependent DCM of the monomial ZMP ``p(s) = s^j``, eq. (9) verbatim.

    :math:`\xi^{mon}_{p,j}(t) = -\{j!\omega^{-j} - e^{-\omega t}
    \sum_{l=0}^{j} {}^jP_{j-l}\, t^l \omega^{-(j-l)}\}` with
    :math:`{}^jP_{j-l} = j!/l!`.

    Args:
        j: Degree of the monomial.
        t: Time [s].
        omega: LIP natural frequency [1/s].

    Returns:
        xi_p [m per unit coefficient]. Ill-conditioned for ``omega t < j``; use
        :func:`xi_mon`.
    """
    fact = math.factorial(j)
    tail = sum(fact / math.factorial(l) * t**l * omega ** (-(j - l)) for l in range(j + 1))
    return -(fact * omega ** (-j) - math.exp(-omega * t) * tail)


def xi_mon(j: int, t: npt.ArrayLike, omega: float) -> np.ndarray:
    r"""Input-dependent DCM of ``p(s) = s^j`` (9), evaluated stably.

    :math:`\xi^{mon}_{p,j}(t) = -\omega\int_0^t e^{-\omega s} s^j ds
    = -j!\,\omega^{-j} P(j+1, \omega t)`, with P the regularized lower
    incomplete gamma function.

    Args:
        j: Degree of the monomial.
        t: Time(s) [s], >= 0.
        omega: LIP natural frequency [1/s].

    Returns:
        xi_p, same shape as ``t``.
    """
    t = np.asarray(t, dtype=float)
    return -math.factorial(j) * omega ** (-j) * gammainc(j + 1, omega * t)


@lru_cache(maxsize=1024)
def xi_mon_relative(degree: int, duration: float, omega: float) -> np.ndarray:
    """``T^-j xi_mon_j(T)`` for j = 0..degree: one relative-time piece, eq. (14)'s factor.

    For a piece ``p(s) = sum_j w_j (s/T)^j`` on ``[0, T]`` the input-dependent DCM
    at its end is ``dot(w, xi_mon_relative(n, T, omega))``.

    Args:
        degree: Polynomial degree n.
        duration: Piece duration T [s].
        omega: LIP natural frequency [1/s].

    Returns:
        Array of shape (degree + 1,).
    """
    a = omega * duration
    j = np.arange(degree + 1)
    # -omega T^-j * int_0^T e^{-omega s} s^j ds = -a * int_0^1 e^{-a u} u^j du
    #                                          = -gamma(j+1) P(j+1, a) / a^j
    out = -_FACT[: degree + 1] * gammainc(j + 1, a) / libm.power(a, j)
    out.setflags(write=False)  # cached: shared between calls
    return out


def xi_poly(w: npt.ArrayLike, t: npt.ArrayLike, omega: float) -> np.ndarray:
    """Input-dependent DCM of an absolute-time polynomial ZMP, eq. (8).

    Args:
        w: Coefficients ``w_0..w_n`` of ``p(s) = sum_j w_j s^j`` [m/s^j].
        t: Time(s) [s].
        omega: LIP natural frequency [1/s].

    Returns:
        xi_p(t) [m].
    """
    w = np.asarray(w, dtype=float)
    out = np.zeros(np.shape(t))
    for j in range(len(w)):
        out = out + w[j] * xi_mon(j, t, omega)
    return out


def xi_piecewise(w: npt.ArrayLike, durations: npt.ArrayLike, omega: float) -> float:
    r"""Input-dependent DCM at the end of a piecewise relative-time polynomial, eq. (14).

    :math:`\xi_p^{pp}(t_{e+1}) = \sum_i\sum_j w_{ij} T_i^{-j} e^{-\omega t_i}
    \xi^{mon}_{p,j}(T_i)`.

    Args:
        w: Coefficients, shape (pieces, degree + 1), of (13).
        durations: T_i [s], shape (pieces,).
        omega: LIP natural frequency [1/s].

    Returns:
        xi_p(t_{e+1}) [m].
    """
    return float(np.dot(a_cyc(np.shape(w)[1] - 1, durations, omega), np.ravel(w)))


def a_cyc(degree: int, durations: npt.ArrayLike, omega: float) -> np.ndarray:
    """Row ``a_cyc`` of the cyclic constraint (16)-(17): xi_p(t_{e+1}) = a_cyc . w.

    Args:
        degree: Polynomial degree n.
        durations: T_i [s] of the pieces.
        omega: LIP natural frequency [1/s].

    Returns:
        Array of shape (pieces * (degree + 1),), piece-major like ``w``.
    """
    durations = np.asarray(durations, dtype=float)
    starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    return np.concatenate([math.exp(-omega * t0) * xi_mon_relative(degree, T, omega)
                           for t0, T in zip(starts, durations, strict=True)])


# --- discrete input, zero-order hold: eqs. (10)-(12) ------------------------------------


@cache
def eulerian(j: int) -> tuple[int, ...]:
    """Eulerian numbers A(j, m), m = 0..j-1 (A(0) = (1,)): the Z-transform table's numerators.

    ``sum_{i>=0} i^j x^i = x * sum_m A(j, m) x^m / (1 - x)^(j+1)`` for j >= 1.
    """
    if j == 0:
        return (1,)
    prev = eulerian(j - 1) if j > 1 else (1,)
    out = []
    for m in range(j):
        a = (m + 1) * prev[m] if m < len(prev) else 0
        b = (j - m) * prev[m - 1] if 0 < m <= len(prev) else 0
        out.append(a + b)
    return tuple(out)


Z_TABLE = {j: eulerian(j) for j in range(MAX_DEGREE + 1)}


def z_monomial(j: int, z: float) -> float:
    r"""Z-transform of the sequence ``i^j``: :math:`\mathcal{Z}[i^j] = \sum_i i^j z^{-i}`, |z| > 1.

    Uses the table of Eulerian numbers up to degree :data:`MAX_DEGREE`.
    """
    if not 0 <= j <= MAX_DEGREE:
        raise ValueError(f"degree {j} outside the Z-transform table (0..{MAX_DEGREE})")
    x = 1.0 / z
    if j == 0:
        return 1.0 / (1.0 - x)
    num = sum(c * x**m for m, c in enumerate(Z_TABLE[j]))
    return x * num / (1.0 - x) ** (j + 1)


def xi_mon_discrete(j: int, k: int, period: float, omega: float) -> float:
    r"""Input-dependent DCM after k samples of the ZOH monomial ``p[i] = (iT)^j``, eq. (12).

    :math:`\xi^{mon}_{p,j}[k] = (z^{-1}-1)\{T^j\mathcal{Z}[i^j] - z^{-k}\sum_l
    \binom{j}{l}(kT)^{j-l}T^l\mathcal{Z}[i^l]\}`, z = e^{omega T}. (The paper
    writes (12) for T = 1 in the sample index; the powers of T restore units.)

    Args:
        j: Degree.
        k: Number of samples.
        period: Sampling period T [s].
        omega: LIP natural frequency [1/s].

    Returns:
        ``xi_p[k]``, in m per unit coefficient. Conditioning degrades as ``omega T -> 0``
        (the table's ``(1 - 1/z)^-(j+1)``); compare with :func:`xi_discrete_sum`.
    """
    z = math.exp(omega * period)
    shifted = sum(math.comb(j, l) * (k * period) ** (j - l) * period**l * z_monomial(l, z)
                  for l in range(j + 1))
    return (1.0 / z - 1.0) * (period**j * z_monomial(j, z) - z ** (-k) * shifted)


def xi_discrete_sum(p: npt.ArrayLike, period: float, omega: float) -> float:
    """Input-dependent DCM of ZOH samples ``p[0..k-1]`` by direct summation, eq. (10)."""
    p = np.asarray(p, dtype=float)
    i = np.arange(len(p))
    return float((math.exp(-omega * period) - 1.0) * np.sum(libm.exp(-i * omega * period) * p))
