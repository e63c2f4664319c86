"""Swing-foot levelling (pushsim.stabilizer.level): the lean carries the target to the plan."""

import math

import mink
import numpy as np
import pytest

from pushsim.stabilizer.level import lean, level_swing, rpy_of


def _rot(axis, angle):
    axis = np.asarray(axis, float)
    return mink.SO3.exp(angle * axis / np.linalg.norm(axis)).as_matrix()


def _yaw(a):
    return _rot([0, 0, 1], a)


def test_no_lean_no_change():
    ref = _yaw(0.4)
    pos, yaw, roll, pitch = level_swing(ref, ref, np.zeros(3), np.array([0.1, 0.2, 0.03]), 0.3)
    np.testing.assert_allclose(pos, [0.1, 0.2, 0.03], atol=1e-12)
    assert (yaw, roll, pitch) == pytest.approx((0.3, 0.0, 0.0), abs=1e-12)


def test_a_heading_error_is_not_a_lean():
    """The IMU yawed against the reference: no tilt, so nothing to level."""
    pos, yaw, roll, pitch = level_swing(_yaw(0.2), _yaw(0.0), np.zeros(3),
                                        np.array([0.1, 0.2, 0.0]), 0.1)
    np.testing.assert_allclose(pos, [0.1, 0.2, 0.0], atol=1e-12)
    assert (yaw, roll, pitch) == pytest.approx((0.1, 0.0, 0.0), abs=1e-12)


@pytest.mark.parametrize("axis, angle, heading", [([0, 1, 0], 0.05, 0.0), ([1, 0, 0], -0.04, 0.3),
                                                  ([1, 2, 0.3], 0.07, -0.5)])
def test_the_lean_carries_the_target_onto_the_plan(axis, angle, heading):
    """Leaning by R_e about the pivot, the commanded pose becomes the planned one: the
    planned point, flat, the planned yaw (mink's roll-pitch-yaw, as the IK builds it)."""
    ref = _yaw(heading)
    measured = _rot(axis, angle) @ ref
    r_e = lean(measured, ref)
    assert r_e[:, 2] == pytest.approx((measured @ ref.T)[:, 2])  # same vertical
    pivot, planned, planned_yaw = np.array([0.02, -0.09, 0.0]), np.array([0.25, 0.1, 0.04]), 0.2
    pos, yaw, roll, pitch = level_swing(measured, ref, pivot, planned, planned_yaw)
    assert np.linalg.norm(pos - planned) > 1e-3  # it did move the target
    np.testing.assert_allclose(pivot + r_e @ (pos - pivot), planned, atol=1e-12)
    commanded = mink.SO3.from_rpy_radians(roll, pitch, yaw).as_matrix()
    np.testing.assert_allclose(r_e @ commanded, _yaw(planned_yaw), atol=1e-12)


def test_rpy_round_trip():
    rng = np.random.default_rng(3)
    for r, p, y in rng.uniform(-1.2, 1.2, (20, 3)):
        got = rpy_of(mink.SO3.from_rpy_radians(r, p, y).as_matrix())
        assert got == pytest.approx((r, p, y), abs=1e-12)
    assert math.isfinite(rpy_of(np.eye(3))[0])
