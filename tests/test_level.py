"""Swing-foot levelling (pushsim.stabilizer.level): the lean carries the target to the plan."""

import math

import mink
import numpy as np
import pytest

from pushsim.stabilizer.level import LEVEL_IN, lean, level_in, level_swing, rpy_of, smoothstep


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


def test_level_in_blends_from_lift_off_into_the_levelled_pose():
    """Nothing of the levelled pose at lift-off, all of it after LEVEL_IN of the swing, C1."""
    pos, yaw, tilt = np.array([0.1, 0.2, 0.03]), 3.1, np.array([0.01, -0.02])
    levelled = (np.array([0.12, 0.19, 0.035]), -3.1, 0.004, 0.006)  # across +-pi from yaw
    t0, t1 = 5.0, 5.5
    p0, y0, k0 = level_in(t0, t0, t1, pos, yaw, tilt, levelled)
    assert p0 == pytest.approx(pos) and y0 == yaw and k0 == pytest.approx(tilt)
    end = t0 + LEVEL_IN * (t1 - t0)
    for t in (end, end + 0.1, t1):
        p1, y1, k1 = level_in(t, t0, t1, pos, yaw, tilt, levelled)
        assert p1 == pytest.approx(levelled[0])
        assert y1 == pytest.approx(yaw + math.remainder(-3.1 - 3.1, math.tau))  # the short way
        assert abs(y1 - yaw) < 0.1
        assert k1 == pytest.approx(levelled[2:])
    mid = level_in(t0 + 0.5 * LEVEL_IN * (t1 - t0), t0, t1, pos, yaw, tilt, levelled)
    assert mid[0] == pytest.approx(0.5 * (pos + levelled[0]))  # smoothstep(0.5) = 0.5
    assert smoothstep(-1.0) == 0.0 and smoothstep(2.0) == 1.0
    h = 1e-6  # C1: the slope is zero at both ends
    assert smoothstep(h) / h < 1e-5 and (1.0 - smoothstep(1.0 - h)) / h < 1e-5
