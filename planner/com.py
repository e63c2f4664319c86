"""The LIP's CoM at a future time for a piecewise-polynomial ZMP: linear in the coefficients.

The planner bounds where a landing may be by where the swing leg's hip will be when the
foot touches down (:class:`pushsim.planner.qp.Legs`), and the hip is over the
CoM. With ``x'' = omega² (x - p)``, the CoM from ``x(0) = x0`` and the DCM
``xi(0) = xi0 = x0 + x'(0) / omega`` is

    x(t) = exp(-omega t) x0 + sinh(omega t) xi0 - omega integral_0^t sinh(omega (t - u)) p(u) du

(the DCM's analytical solution, paper eqs. (6)-(8), filtered by ``x' = omega (xi - x)``).
With the ZMP the relative-time polynomials (13) of the horizon's pieces, the integral is
linear in their monomial coefficients: :func:`com_rows`. The desired model's ZMP is the
plan's plus the virtual ZMP (37), predicted as ``virt(0) exp(-rate s)`` (38): its part is
in :func:`com_free` with the initial state's.

Each piece's integral is by Gauss-Legendre quadrature of ``QUAD_NODES`` nodes: the
integrand is a polynomial of degree <= 9 times an exponential with ``omega T`` <= 4 over a
piece, for which 16 nodes are exact to rounding (tests/test_com.py checks the rows against
the LIP integrated tick by tick).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import numpy.typing as npt

QUAD_NODES = 16


@cache
def _nodes() -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(QUAD_NODES)
    return 0.5 * (x + 1.0), 0.5 * w


def com_rows(degree: int, durations: npt.ArrayLike, omega: float) -> np.ndarray:
    """Rows R (pieces, degree + 1) with ``x(t_e) = free - omega sum_i R_i . w_i``.

    ``t_e`` is the end of the last of ``durations`` [s]; ``w_i`` the monomial coefficients
    of piece i in its relative time ``t' = (u - t_i) / T_i`` (13);
    ``R_ij = T_i integral_0^1 sinh(omega (t_e - t_i - T_i t')) t'^j dt'``.
    """
    d = np.asarray(durations, float)
    t_end = float(d.sum())
    starts = np.concatenate([[0.0], np.cumsum(d)[:-1]])
    tau, wq = _nodes()
    powers = tau[:, None] ** np.arange(degree + 1)[None, :]  # (nodes, n + 1)
    rows = np.empty((len(d), degree + 1))
    for i, (t_i, T) in enumerate(zip(starts, d, strict=True)):
        kernel = np.sinh(omega * (t_end - t_i - T * tau))  # (nodes,)
        rows[i] = T * (wq * kernel) @ powers
    return rows


def com_free(x0: npt.ArrayLike, xi0: npt.ArrayLike, t: float, omega: float,
             virt: npt.ArrayLike = (0.0, 0.0), rate: float = 0.0) -> np.ndarray:
    """The part of ``x(t)`` [m] that no plan coefficient moves: the state now and (38).

    ``exp(-omega t) x0 + sinh(omega t) xi0 - omega integral_0^t sinh(omega (t - u))
    virt exp(-rate u) du``, the last in closed form:
    ``(omega / 2) [e^(omega t) (1 - e^(-(omega + rate) t)) / (omega + rate)
    - e^(-omega t) (e^((omega - rate) t) - 1) / (omega - rate)]``, whose second fraction is
    ``t`` at ``rate = omega``.
    """
    x0, xi0, virt = (np.asarray(a, float) for a in (x0, xi0, virt))
    grow, decay = math.exp(omega * t), math.exp(-omega * t)
    first = grow * -math.expm1(-(omega + rate) * t) / (omega + rate)
    k = omega - rate
    second = decay * (math.expm1(k * t) / k if abs(k * t) > 1e-12 else t)
    integral = 0.5 * (first - second)
    return decay * x0 + math.sinh(omega * t) * xi0 - omega * integral * virt
