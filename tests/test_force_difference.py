"""Foot force difference control (pushsim.stabilizer.force_difference): sign, saturation,
return to zero, and the split it realizes."""

from __future__ import annotations

import pytest

from pushsim.planner.gait import LEFT, RIGHT
from pushsim.stabilizer import ForceDifference

DT = 0.002


def test_the_foot_that_should_carry_more_is_lowered():
    fd = ForceDifference(damping=1.0e4, recover=0.1)
    lift = fd.update(0.75, 400.0, 400.0, DT)  # left 75 % asked, measured 50/50
    # dF_des = (2 * 0.75 - 1) * 800 = 400 N, measured 0: z' = 400 / 1e4 = 0.04 m/s
    assert fd.z == pytest.approx(0.04 * DT)
    assert lift[LEFT] < 0.0 < lift[RIGHT] and lift[LEFT] == -lift[RIGHT]
    z = fd.z
    fd.update(0.75, 600.0, 200.0, DT)  # the split is right: only the leak acts
    assert fd.z == pytest.approx(z - z / 0.1 * DT)


def test_mirrored_demand_gives_the_mirrored_offset():
    left, right = ForceDifference(1.0e4), ForceDifference(1.0e4)
    a = left.update(0.8333, 300.0, 500.0, DT)
    b = right.update(1.0 - 0.8333, 500.0, 300.0, DT)
    assert a[LEFT] == pytest.approx(b[RIGHT]) and a[RIGHT] == pytest.approx(b[LEFT])
    assert a[LEFT] < 0.0  # the left foot should carry more: lowered


def test_a_share_beyond_the_feet_asks_no_more_than_all_the_load():
    """The share is clipped to [0, 1]: all the load of one foot, never more."""
    inside, beyond = ForceDifference(1.0e4), ForceDifference(1.0e4)
    inside.update(1.0, 400.0, 400.0, DT)
    beyond.update(3.0, 400.0, 400.0, DT)
    assert inside.z == pytest.approx(beyond.z) == pytest.approx(800.0 / 1.0e4 * DT)


def test_height_difference_saturates():
    fd = ForceDifference(damping=1.0e2, max_z=0.02)
    for _ in range(2000):
        lift = fd.update(1.0, 0.0, 800.0, DT)  # the left foot never takes the load
    assert fd.z == pytest.approx(0.02)
    assert lift == {LEFT: pytest.approx(-0.01), RIGHT: pytest.approx(0.01)}


def test_single_support_returns_to_zero():
    fd = ForceDifference(damping=1.0e4, recover=0.1)
    for _ in range(50):
        fd.update(1.0, 400.0, 400.0, DT)
    assert fd.z > 0.0
    for _ in range(500):  # 1 s = 10 time constants
        fd.update(None, 800.0, 0.0, DT)
    assert abs(fd.z) < 1e-4 * 0.02


def test_an_unloaded_robot_only_relaxes():
    fd = ForceDifference(damping=1.0e4)
    fd.update(1.0, 0.4, 0.4, DT)  # 0.8 N in all: airborne
    assert fd.z == 0.0


@pytest.mark.parametrize("field", ["damping", "recover", "max_z"])
def test_bad_parameters_are_refused(field):
    kwargs = {"damping": 1.0e4, field: 0.0}
    with pytest.raises(ValueError, match=f"{field} must be > 0"):
        ForceDifference(**kwargs)
