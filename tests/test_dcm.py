"""DCM closed forms (eqs. 6-14) against numerical integration, degrees 0-9."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from pushsim.planner.dcm import (
    MAX_DEGREE,
    a_cyc,
    eulerian,
    xi_discrete_sum,
    xi_mon,
    xi_mon_discrete,
    xi_mon_eq9,
    xi_mon_relative,
    xi_piecewise,
    xi_poly,
    z_monomial,
)

OMEGAS = [2.5, math.sqrt(9.81 / 0.87), 4.5]
TIMES = [0.01, 0.1, 0.25, 0.5, 0.75, 1.5]
RTOL = 1e-9


def integral(f, t0, t1, omega):
    """-omega * int_t0^t1 exp(-omega s) f(s) ds by adaptive quadrature."""
    val, _ = quad(lambda s: math.exp(-omega * s) * f(s), t0, t1, epsabs=0, epsrel=1e-12,
                  limit=200)
    return -omega * val


@pytest.mark.parametrize("omega", OMEGAS)
@pytest.mark.parametrize("j", range(MAX_DEGREE + 1))
def test_monomial_matches_quadrature(j, omega):
    for t in TIMES:
        ref = integral(lambda s: s**j, 0.0, t, omega)
        assert float(xi_mon(j, t, omega)) == pytest.approx(ref, rel=RTOL, abs=0)


@pytest.mark.parametrize("j", range(MAX_DEGREE + 1))
def test_eq9_verbatim_agrees_where_conditioned(j):
    """The paper's (9) as written equals the stable form once omega t > j + 2."""
    omega = 3.4
    for t in np.linspace((j + 2.5) / omega, 6.0, 7):
        assert xi_mon_eq9(j, t, omega) == pytest.approx(float(xi_mon(j, t, omega)), rel=1e-11)


@pytest.mark.parametrize("omega", OMEGAS)
def test_polynomial_eq8_and_lip_ode(omega):
    """(8) against quadrature, and xi(t) = e^{wt}(xi0 + xi_p) against integrating the LIP (1)."""
    rng = np.random.default_rng(1)
    w = rng.normal(size=MAX_DEGREE + 1) * 0.1
    p = lambda s: np.polynomial.polynomial.polyval(s, w)  # noqa: E731
    x0, v0 = 0.02, 0.3
    sol = solve_ivp(lambda _, y: [y[1], omega**2 * (y[0] - p(_))], (0, 1.2), [x0, v0],
                    method="DOP853", rtol=1e-13, atol=1e-14, dense_output=True)
    for t in TIMES[:-1]:
        assert float(xi_poly(w, t, omega)) == pytest.approx(integral(p, 0, t, omega), rel=RTOL)
        x, v = sol.sol(t)
        xi_ode = x + v / omega
        xi_closed = math.exp(omega * t) * (x0 + v0 / omega + float(xi_poly(w, t, omega)))
        assert xi_closed == pytest.approx(xi_ode, rel=1e-9)


@pytest.mark.parametrize("degree", range(MAX_DEGREE + 1))
def test_piecewise_relative_time_eq14(degree):
    """(13)-(14): several pieces of different durations, against quadrature of p(t)."""
    omega = OMEGAS[1]
    rng = np.random.default_rng(degree)
    durations = np.array([0.13, 0.25, 0.5, 0.25, 0.5])
    w = rng.normal(size=(len(durations), degree + 1)) * 0.05
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    ref = 0.0
    for i, T in enumerate(durations):
        piece = lambda s, i=i, T=T: np.polynomial.polynomial.polyval((s - starts[i]) / T, w[i])  # noqa: E731
        ref += integral(piece, starts[i], starts[i + 1], omega)
    assert xi_piecewise(w, durations, omega) == pytest.approx(ref, rel=RTOL)
    assert a_cyc(degree, durations, omega).shape == (len(durations) * (degree + 1),)


@pytest.mark.parametrize("omega", OMEGAS)
def test_relative_piece_factor(omega):
    for T in (0.05, 0.25, 0.5, 2.0):
        for j, val in enumerate(xi_mon_relative(MAX_DEGREE, T, omega)):
            ref = integral(lambda s, j=j, T=T: (s / T) ** j, 0, T, omega)
            assert val == pytest.approx(ref, rel=RTOL)


def test_eulerian_table():
    assert eulerian(1) == (1,) and eulerian(3) == (1, 4, 1) and eulerian(4) == (1, 11, 11, 1)
    for j in range(1, MAX_DEGREE + 1):
        assert sum(eulerian(j)) == math.factorial(j)


@pytest.mark.parametrize("j", range(MAX_DEGREE + 1))
def test_z_transform_table(j):
    for z in (1.5, 3.0, 10.0):
        ref = sum(i**j * z ** (-i) for i in range(4000))
        assert z_monomial(j, z) == pytest.approx(ref, rel=1e-11)


@pytest.mark.parametrize("omega", OMEGAS)
@pytest.mark.parametrize("j", range(MAX_DEGREE + 1))
def test_discrete_eq12_against_sum_and_zoh_integral(j, omega):
    """(12) equals the direct sum (10), which equals integrating the ZOH input exactly."""
    for period, k in ((0.1, 7), (0.25, 4), (0.5, 3)):
        samples = [(i * period) ** j for i in range(k)]
        direct = xi_discrete_sum(samples, period, omega)
        zoh = sum(integral(lambda s, v=v: v, i * period, (i + 1) * period, omega)
                  for i, v in enumerate(samples))
        assert direct == pytest.approx(zoh, rel=1e-12, abs=1e-300)
        scale = max(abs(direct), period**j)
        assert abs(xi_mon_discrete(j, k, period, omega) - direct) <= RTOL * scale
