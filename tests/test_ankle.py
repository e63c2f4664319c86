"""Ankle damping control (pushsim.stabilizer.ankle): sign, saturation, return to flat,
and the frame of a turned foot."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushsim.planner.gait import LEFT, RIGHT
from pushsim.stabilizer import FootCompliance, FootWrench

DT = 0.002
FULL = 85.0 * 9.81  # [N]


def loaded(cop, force=FULL) -> FootWrench:
    return FootWrench(force, np.asarray(cop, float), True)


def test_a_cop_that_must_move_forward_pitches_the_toes_down():
    fc = FootCompliance(damping=150.0)
    roll, pitch = fc.update(LEFT, loaded([0.0, 0.09]), np.array([0.01, 0.09]), DT)
    assert pitch == pytest.approx(FULL * 0.01 / 150.0 * DT)  # f_z e / D, one step
    assert roll == 0.0
    assert np.all(fc.tilt[RIGHT] == 0.0)  # the other foot untouched


def test_a_cop_that_must_move_left_rolls_the_left_edge_down():
    fc = FootCompliance(damping=150.0)
    roll, pitch = fc.update(RIGHT, loaded([0.0, -0.09]), np.array([0.0, -0.08]), DT)
    assert roll == pytest.approx(-FULL * 0.01 / 150.0 * DT) and pitch == 0.0


def test_under_yaw_the_error_is_read_in_the_foot_frame():
    """A foot turned 90 degrees left: a world +y error is along the foot's own x, so it
    pitches; a world +x error is to the foot's right, so it rolls right edge down."""
    fc = FootCompliance(damping=150.0)
    yaw = math.pi / 2
    roll, pitch = fc.update(LEFT, loaded([0.0, 0.0]), np.array([0.0, 0.01]), DT, yaw)
    assert pitch == pytest.approx(FULL * 0.01 / 150.0 * DT) and roll == pytest.approx(0.0)
    fc = FootCompliance(damping=150.0)
    roll, pitch = fc.update(LEFT, loaded([0.0, 0.0]), np.array([0.01, 0.0]), DT, yaw)
    assert roll == pytest.approx(FULL * 0.01 / 150.0 * DT) and pitch == pytest.approx(0.0)
    # the same error at yaw 0 pitches instead: the turn is what made it roll
    fc = FootCompliance(damping=150.0)
    roll0, pitch0 = fc.update(LEFT, loaded([0.0, 0.0]), np.array([0.01, 0.0]), DT, 0.0)
    assert pitch0 == pytest.approx(roll) and roll0 == 0.0


def test_tilt_saturates_and_a_small_held_error_settles_inside():
    """A CoP error that never closes settles where the leak balances it, T f_z e / D; past
    the limit it saturates."""
    fc = FootCompliance(damping=150.0, recover=0.3, max_tilt=math.radians(8.0))
    for _ in range(5000):
        tilt = fc.update(LEFT, loaded([0.0, 0.0]), np.array([0.1, -0.02]), DT)
    assert 0.3 * FULL * 0.1 / 150.0 > math.radians(8.0)
    assert tilt[1] == pytest.approx(math.radians(8.0))  # pitch at its limit
    assert tilt[0] == pytest.approx(0.3 * FULL * 0.02 / 150.0, rel=1e-6)  # right edge down


def test_an_unloaded_or_released_foot_returns_to_flat():
    fc = FootCompliance(damping=150.0, recover=0.3)
    for _ in range(200):
        fc.update(LEFT, loaded([0.0, 0.0]), np.array([0.02, 0.01]), DT)
    start = fc.tilt[LEFT].copy()
    assert np.all(np.abs(start) > 0.0)
    unloaded = FootWrench(5.0, np.zeros(2), False)
    fc.update(LEFT, unloaded, np.array([0.02, 0.01]), DT)  # a target but no load: relax
    np.testing.assert_allclose(fc.tilt[LEFT], start * (1.0 - DT / 0.3))
    for _ in range(1500):  # 3 s = 10 time constants, released (no target)
        fc.update(LEFT, loaded([0.0, 0.0]), None, DT)
    assert np.all(np.abs(fc.tilt[LEFT]) < 1e-4 * np.abs(start))


@pytest.mark.parametrize("field", ["damping", "recover", "max_tilt"])
def test_bad_parameters_are_refused(field):
    with pytest.raises(ValueError, match=f"{field} must be > 0"):
        FootCompliance(**{field: -1.0})
