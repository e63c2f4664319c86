"""The modified ZMP as per-foot CoP targets (pushsim.stabilizer.distribution)."""

from __future__ import annotations

import numpy as np
import pytest

from pushsim.planner.gait import LEFT, RIGHT, Phase
from pushsim.planner.support import Foot, Sole, polygon
from pushsim.stabilizer import desired_cops

FEET = {LEFT: Foot(0.0, 0.09), RIGHT: Foot(0.0, -0.09)}
SOLE = Sole(margin=0.01)


def test_single_support_gives_the_stance_foot_everything():
    ss = Phase("ss", 3, 1.0, 1.5, RIGHT)
    p_mod = np.array([0.03, -0.07])
    cops = desired_cops(ss, FEET, p_mod, np.array([0.0, -0.09]), SOLE)
    assert cops[LEFT] is None
    np.testing.assert_array_equal(cops[RIGHT], p_mod)


@pytest.mark.parametrize("kind", ["ds", "stand"])
def test_double_support_shifts_each_foot_by_the_stabilizers_offset(kind):
    ds = Phase(kind, 3, 0.75, 1.0, LEFT)
    p_ref = np.array([0.0, 0.02])
    offset = np.array([0.02, -0.01])
    cops = desired_cops(ds, FEET, p_ref + offset, p_ref, SOLE)
    for side in (LEFT, RIGHT):
        np.testing.assert_allclose(cops[side], FEET[side].xy + offset)


def test_targets_are_clipped_to_each_sole():
    ds = Phase("ds", 3, 0.75, 1.0, LEFT)
    p_ref = np.zeros(2)
    cops = desired_cops(ds, FEET, p_ref + np.array([0.5, 0.0]), p_ref, SOLE)
    front = SOLE.front - SOLE.margin
    for side in (LEFT, RIGHT):
        assert cops[side][0] == pytest.approx(front)  # as far forward as the sole allows
        assert cops[side][1] == pytest.approx(FEET[side].y)


def test_a_turned_foot_clips_to_its_own_sole():
    feet = {LEFT: Foot(0.0, 0.09, np.pi / 2), RIGHT: Foot(0.0, -0.09, np.pi / 2)}
    ds = Phase("ds", 3, 0.75, 1.0, LEFT)
    p_ref = np.zeros(2)
    cops = desired_cops(ds, feet, p_ref + np.array([0.0, 0.5]), p_ref, SOLE)
    for side in (LEFT, RIGHT):  # the foot points along +y: its front is at y + front
        ring = polygon((feet[side],), SOLE)
        assert cops[side][1] == pytest.approx(feet[side].y + SOLE.front - SOLE.margin)
        assert ring[:, 1].max() == pytest.approx(cops[side][1])
