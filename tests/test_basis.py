"""Relative-time polynomial pieces: H-bar (25) against quadrature, the Bernstein map, rows."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from pushsim.planner.basis import bernstein_to_monomial, evaluate, h_bar, subdivision, time_row


@pytest.mark.parametrize("degree", [3, 5, 9])
def test_h_bar_is_integral_of_squared_acceleration(degree):
    rng = np.random.default_rng(degree)
    w = rng.normal(size=degree + 1)
    T = 0.37
    acc = lambda t: evaluate(w, t / T, order=2, duration=T)[0]  # noqa: E731
    ref, _ = quad(lambda t: acc(t) ** 2, 0, T, epsrel=1e-12, limit=200)
    assert w @ h_bar(degree) @ w / T**3 == pytest.approx(ref, rel=1e-9)


@pytest.mark.parametrize("degree", [3, 9])
def test_bernstein_map_is_exact(degree):
    rng = np.random.default_rng(1)
    c = rng.normal(size=degree + 1)
    w = bernstein_to_monomial(degree) @ c
    for tau in np.linspace(0, 1, 11):
        bern = sum(c[k] * math.comb(degree, k) * tau**k * (1 - tau) ** (degree - k)
                   for k in range(degree + 1))
        assert evaluate(w, tau)[0] == pytest.approx(bern, abs=1e-12)


def test_time_rows_against_finite_differences():
    rng = np.random.default_rng(2)
    w, T, tau, h = rng.normal(size=10), 0.5, 0.3, 1e-5
    p = lambda s: time_row(9, s / T) @ w  # noqa: E731
    t = tau * T
    assert time_row(9, tau, 1, T) @ w == pytest.approx((p(t + h) - p(t - h)) / (2 * h), rel=1e-6)
    assert time_row(9, tau, 2, T) @ w == pytest.approx(
        (p(t + h) - 2 * p(t) + p(t - h)) / h**2, rel=1e-4)


@pytest.mark.parametrize("start, stop", [(0.0, 0.5), (0.5, 1.0), (0.2, 0.7), (0.3, 1.0)])
def test_subdivision_is_the_restricted_curve(start, stop):
    rng = np.random.default_rng(3)
    c = rng.normal(size=10)
    m = bernstein_to_monomial(9)
    s = np.linspace(0.0, 1.0, 11)
    sub = subdivision(9, start, stop)
    np.testing.assert_allclose(evaluate(m @ (sub @ c), s),
                               evaluate(m @ c, start + (stop - start) * s), atol=1e-10)
    assert np.all(sub >= -1e-15)  # convex weights: the sub-curve's hull lies in the piece's
    np.testing.assert_allclose(sub.sum(axis=1), 1.0)


def test_time_row_is_the_rows_definition_to_the_bit():
    """time_row's cached factors give perm(j, order) tau^(j - order) / T^order exactly."""
    rng = np.random.default_rng(0)
    for k in range(3000):
        degree, order = int(rng.integers(3, 12)), int(rng.integers(0, 4))
        tau = float(rng.random()) if k % 7 else float(k % 2)
        duration = float(rng.uniform(0.05, 2.0))
        want = np.zeros(degree + 1)
        for j in range(order, degree + 1):
            want[j] = math.perm(j, order) * tau ** (j - order)
        assert np.array_equal(time_row(degree, tau, order, duration), want / duration**order)
