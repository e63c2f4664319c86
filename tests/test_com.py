"""The CoM rows of pushsim.planner.com against the LIP integrated tick by tick."""

import math

import numpy as np
import pytest

from pushsim.planner.com import com_free, com_rows
from pushsim.stabilizer.laws import LipState, lip_step

OMEGA = math.sqrt(9.81 / 0.87)


def _integrate(x0, v0, pieces, durations, virt, rate, dt=1e-4):
    """x(t_end) of x'' = omega² (x - p - virt e^(-rate t)), p the pieces' polynomials."""
    state = LipState(np.array([x0, 0.0]), np.array([v0, 0.0]))
    t = 0.0
    for w, T in zip(pieces, durations, strict=True):
        n = round(T / dt)
        h = T / n
        for k in range(n):
            tau = (k + 0.5) / n  # midpoint hold: second order in h
            p = float(np.polyval(w[::-1], tau)) + virt * math.exp(-rate * (t + 0.5 * h))
            state = lip_step(state, (p, 0.0), h, OMEGA)
            t += h
    return float(state.x[0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_com_rows_match_integration(seed):
    rng = np.random.default_rng(seed)
    durations = rng.uniform(0.05, 0.5, size=3)
    pieces = [rng.normal(0.0, 0.1, size=10) for _ in durations]
    x0, v0, virt, rate = 0.02, 0.4, 0.05, 6.0
    xi0 = x0 + v0 / OMEGA
    rows = com_rows(9, durations, OMEGA)
    t = float(durations.sum())
    closed = com_free([x0, 0.0], [xi0, 0.0], t, OMEGA, [virt, 0.0], rate)[0] \
        - OMEGA * sum(r @ w for r, w in zip(rows, pieces, strict=True))
    assert closed == pytest.approx(_integrate(x0, v0, pieces, durations, virt, rate), abs=2e-6)


def test_com_free_at_rate_omega_is_the_limit():
    """The closed form's 0/0 at rate = omega is its limit: rates just either side agree."""
    t = 0.4
    at = com_free([0.0, 0.0], [0.0, 0.0], t, OMEGA, [1.0, 0.0], OMEGA)[0]
    for eps in (1e-6, -1e-6):
        near = com_free([0.0, 0.0], [0.0, 0.0], t, OMEGA, [1.0, 0.0], OMEGA + eps)[0]
        assert near == pytest.approx(at, rel=1e-6)


def test_a_zmp_held_under_the_com_keeps_it_there():
    """p = x0 constant, at rest: the CoM stays (rows and free part cancel exactly)."""
    durations = [0.3, 0.2]
    rows = com_rows(9, durations, OMEGA)
    w = np.zeros(10)
    w[0] = 0.7
    x = com_free([0.7, 0.0], [0.7, 0.0], 0.5, OMEGA)[0] - OMEGA * sum(r @ w for r in rows)
    assert x == pytest.approx(0.7, abs=1e-12)
