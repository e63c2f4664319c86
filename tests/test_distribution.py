"""The modified ZMP as per-foot CoP targets and a load split (pushsim.stabilizer.distribution)."""

from __future__ import annotations

import numpy as np
import pytest

from pushsim.planner.gait import LEFT, RIGHT, Phase
from pushsim.planner.support import Foot, Sole, polygon, region
from pushsim.stabilizer import distribute

FEET = {LEFT: Foot(0.0, 0.09), RIGHT: Foot(0.0, -0.09)}
SOLE = Sole(margin=0.005)
DS = Phase("ds", 3, 0.75, 1.0, LEFT)


def _asked(split) -> np.ndarray:
    """The ZMP the split and the CoP targets add up to."""
    return split.share * split.cops[LEFT] + (1.0 - split.share) * split.cops[RIGHT]


def _inside(split, feet) -> bool:
    return all(region((feet[s],), SOLE).contains(split.cops[s], tol=1e-9) for s in (LEFT, RIGHT))


def test_single_support_gives_the_stance_foot_everything():
    ss = Phase("ss", 3, 1.0, 1.5, RIGHT)
    p_mod = np.array([0.03, -0.07])
    split = distribute(ss, FEET, p_mod, SOLE)
    assert split.cops[LEFT] is None and split.share is None
    np.testing.assert_array_equal(split.cops[RIGHT], p_mod)


@pytest.mark.parametrize("kind", ["ds", "stand"])
def test_along_the_ankles_it_is_the_split_and_across_them_the_cops(kind):
    """Side by side: 3/4 of the way to the left ankle is a 75 % share; the 2 cm forward
    is each CoP's."""
    split = distribute(Phase(kind, 3, 0.75, 1.0, LEFT), FEET, np.array([0.02, 0.045]), SOLE)
    assert split.share == pytest.approx(0.75)
    for side in (LEFT, RIGHT):
        np.testing.assert_allclose(split.cops[side], FEET[side].xy + [0.02, 0.0])


def test_staggered_feet_realize_a_zmp_off_the_ankle_axis():
    """Walking: the plan's ZMP runs from the rear toe to the front heel, off the axis. The
    shares and CoPs sum to it (the old law, the ankles shifted by the stabilizer's offset
    with the share from the axis, missed it by the point's distance to the axis)."""
    feet = {LEFT: Foot(0.225, 0.09), RIGHT: Foot(0.0, -0.09)}
    p_mod = np.array([0.14, -0.02])  # the rear (right) toe toward the front heel
    split = distribute(DS, feet, p_mod, SOLE)
    np.testing.assert_allclose(_asked(split), p_mod, atol=1e-9)
    assert _inside(split, feet)


def test_every_zmp_in_the_feet_hull_is_realized_exactly():
    """Random footholds (staggered, turned) and ZMPs anywhere in the two soles' hull,
    its vertices included, where the closed form clips and the QP takes over."""
    rng = np.random.default_rng(7)
    for k in range(400):
        yaw = 0.3 * rng.normal()
        feet = {LEFT: Foot(*(rng.normal(size=2) * [0.15, 0.02] + [0.0, 0.09]),
                           yaw + 0.1 * rng.normal()),
                RIGHT: Foot(*(rng.normal(size=2) * [0.15, 0.02] + [0.0, -0.09]), yaw)}
        hull = polygon((feet[LEFT], feet[RIGHT]), SOLE)
        p_mod = rng.dirichlet(0.3 * np.ones(len(hull))) @ hull
        if k % 4 == 0:  # a vertex of the hull: one foot's corner carries everything
            p_mod = hull[rng.integers(len(hull))]
        split = distribute(DS, feet, p_mod, SOLE)
        assert 0.0 <= split.share <= 1.0
        assert _inside(split, feet)
        np.testing.assert_allclose(_asked(split), p_mod, atol=1e-7)


def test_the_heels_diagonal_needs_the_qp_and_is_exact():
    """After a backward push walking, p_mod slides along the hull's edge from the rear heel
    to the front heel. The closed form's CoPs leave the soles there (each ankle shifted by
    the point's offset from the ankle axis); the QP's still sum to p_mod."""
    feet = {LEFT: Foot(0.214, 0.089), RIGHT: Foot(0.0, -0.089)}
    hull = polygon((feet[LEFT], feet[RIGHT]), SOLE)
    left = {tuple(v) for v in polygon((feet[LEFT],), SOLE)}
    edges = [(a, b) for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True)
             if (tuple(a) in left) != (tuple(b) in left)]
    a, b = min(edges, key=lambda e: e[0][0] + e[1][0])  # the rear one of the two
    for s in (0.2, 0.5, 0.8):
        p_mod = a + s * (b - a)
        split = distribute(DS, feet, p_mod, SOLE)
        np.testing.assert_allclose(_asked(split), p_mod, atol=1e-7)
        assert _inside(split, feet)
        assert 0.0 < split.share < 1.0  # both heels loaded
        axis = feet[LEFT].xy - feet[RIGHT].xy
        share = np.clip((p_mod - feet[RIGHT].xy) @ axis / (axis @ axis), 0.0, 1.0)
        shifted = feet[LEFT].xy + p_mod - (feet[RIGHT].xy + share * axis)
        assert not region((feet[LEFT],), SOLE).contains(shifted)  # the closed form clips


def test_outside_the_hull_it_keeps_each_cop_in_its_sole():
    split = distribute(DS, FEET, np.array([0.5, 0.0]), SOLE)
    front = SOLE.front - SOLE.margin
    for side in (LEFT, RIGHT):  # as far forward as each sole allows
        assert split.cops[side][0] == pytest.approx(front)
    assert _inside(split, FEET)


def test_a_turned_foot_clips_to_its_own_sole():
    feet = {LEFT: Foot(0.0, 0.09, np.pi / 2), RIGHT: Foot(0.0, -0.09, np.pi / 2)}
    split = distribute(DS, feet, np.array([0.0, 0.5]), SOLE)
    for side in (LEFT, RIGHT):  # the foot points along +y: its front is at y + front
        ring = polygon((feet[side],), SOLE)
        assert ring[:, 1].max() == pytest.approx(split.cops[side][1])
