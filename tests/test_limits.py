"""Physical push limits (planner/limits.py) against DESIGN.md's table and LIP integration."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from pushsim.planner.limits import forward_push_limits, half_sine_factor
from pushsim.stabilizer.laws import LipState, lip_step

OMEGA_085 = math.sqrt(9.81 / 0.85)


def test_design_table():
    lim = forward_push_limits(85.0, OMEGA_085, 0.14, 0.4, 0.5, 0.75)
    assert lim.no_step == pytest.approx(40.4, abs=0.05)
    assert lim.steps == pytest.approx(63.4, abs=0.05)
    assert lim.delta_v(85.0)[0] == pytest.approx(0.475, abs=0.005)


def _captured(impulse: float, steps: int, omega: float = OMEGA_085) -> bool:
    """LIP after a kick at single-support start: ZMP at the toe, steps of 0.4 m at fixed times."""
    s = LipState(np.zeros(2), np.array([impulse / 85.0, 0.0]))
    toe, dt, t, landed = 0.14, 1e-3, 0.0, 0
    for _ in range(int(6.0 / dt)):
        if landed < steps and t >= 0.5 + 0.75 * landed - 1e-12:
            toe += 0.4
            landed += 1
        s = lip_step(s, np.array([toe, 0.0]), dt, omega)
        t += dt
        if s.dcm(omega)[0] - toe > 0.5:
            return False
    return s.dcm(omega)[0] <= toe + 1e-6


@pytest.mark.parametrize("which, steps", [("no_step", 0), ("one_step", 1), ("steps", 8)])
def test_limits_against_integration(which, steps):
    lim = getattr(forward_push_limits(85.0, OMEGA_085, 0.14, 0.4, 0.5, 0.75), which)
    assert _captured(0.995 * lim, steps)
    assert not _captured(1.005 * lim, steps)


def test_half_sine_factor_against_quadrature():
    omega, d = 3.36, 0.05
    num, _ = quad(lambda s: math.sin(math.pi * s / d) * math.exp(-omega * s), 0, d)
    assert half_sine_factor(d, omega) == pytest.approx(num / (2 * d / math.pi), rel=1e-10)
