"""The angular-momentum laws alone (pushsim.stabilizer.momentum, stabilizer.hip.trunk_excess)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushsim.planner.gait import LEFT, RIGHT
from pushsim.stabilizer.hip import to_heading, trunk_excess
from pushsim.stabilizer.laws import momentum_accel, momentum_dcm_offset
from pushsim.stabilizer.momentum import MomentumFeed, push_velocity

M, Z, DT = 85.0, 0.87, 0.002
OMEGA = math.sqrt(9.81 / Z)


def test_push_velocity_is_the_excess_past_the_deadband_as_com_velocity():
    # a torso push of 30 N·s forward at 0.29 m above the CoM: L_y = +8.7 N·m·s
    ref = np.array([0.0, 0.5])
    measured = ref + np.array([0.0, 8.7])
    v = push_velocity(measured, ref, 0.0, None, 1.0, 1.5, M, Z)
    assert v == pytest.approx([(8.7 - 1.5) / (M * Z), 0.0])  # forward, (L_y, -L_x) / (m z)
    assert push_velocity(measured, ref, 0.0, None, 0.5, 1.5, M, Z) == pytest.approx(0.5 * v)


def test_push_velocity_is_zero_inside_the_deadband_and_takes_out_what_the_trunk_holds():
    ref = np.array([0.3, -0.2])
    assert push_velocity(ref + [1.0, -1.0], ref, 0.7, None, 1.0, 1.5, M, Z) == 0.0
    stored = np.array([0.0, 7.0])  # the trunk holds most of the pitch excess
    v = push_velocity(ref + [0.0, 8.7], ref, 0.0, stored, 1.0, 1.5, M, Z)
    assert v == pytest.approx([(8.7 - 7.0 - 1.5) / (M * Z), 0.0])


def test_push_velocity_takes_its_deadband_in_the_heading_frame():
    yaw = math.radians(90.0)  # heading along world +y: a world roll momentum is its pitch
    ref = np.zeros(2)
    excess_world = np.array([-4.0, 0.0])
    v = push_velocity(excess_world, ref, yaw, None, 1.0, 1.5, M, Z)
    over = to_heading(excess_world, yaw)
    assert over == pytest.approx([0.0, 4.0])
    assert np.linalg.norm(v) == pytest.approx(2.5 / (M * Z))
    assert v == pytest.approx([0.0, 2.5 / (M * Z)])  # (L_y, -L_x) / (m z) of the world excess


def test_trunk_excess_leaves_a_roll_toward_the_swing_side_to_the_step():
    ref, yaw = np.zeros(2), 0.0
    # a momentum about +x tips the upper body toward -y, the right: on the left foot that
    # is toward the swing side, and the trunk leaves it to the step
    roll_right = np.array([2.0, 1.0])
    assert trunk_excess(roll_right, ref, yaw, LEFT, False) == pytest.approx([0.0, 1.0])
    assert trunk_excess(roll_right, ref, yaw, RIGHT, False) == pytest.approx([2.0, 1.0])
    assert trunk_excess(roll_right, ref, yaw, None, False) == pytest.approx([2.0, 1.0])
    assert trunk_excess(roll_right, ref, yaw, None, True) == pytest.approx([0.0, 0.0])


def test_the_feed_integrates_the_filtered_momentum_rate_and_holds_across_a_rebase():
    feed = MomentumFeed(1.0, 0.01, M, Z, OMEGA)
    ang = np.array([0.0, 0.0])
    assert feed.update(ang, False, DT) == pytest.approx([0.0, 0.0])
    step = np.array([0.0, 3.0])  # the reference's L_y steps to 3 N·m·s
    a = feed.update(step, False, DT)
    filtered = 3.0 * DT / (0.01 + DT)
    assert feed.filtered == pytest.approx([0.0, filtered])
    assert a == pytest.approx(momentum_accel([0.0, filtered / DT], M, Z))
    assert feed.dcm_offset == pytest.approx(momentum_dcm_offset(feed.filtered, M, Z, OMEGA))
    before = feed.filtered.copy()
    held = feed.update(np.array([0.0, 13.0]), True, DT)  # a re-base's jump: held still
    assert feed.filtered == pytest.approx(before) and held == pytest.approx([0.0, 0.0])
    # integrating the acceleration over the run gives back the momentum's velocity change
    total = np.zeros(2)
    feed = MomentumFeed(1.0, 0.01, M, Z, OMEGA)
    feed.update(np.zeros(2), False, DT)
    for _ in range(500):
        total += feed.update(step, False, DT) * DT
    assert total == pytest.approx([-3.0 / (M * Z), 0.0], rel=1e-6)


def test_the_feed_off_adds_nothing():
    feed = MomentumFeed(0.0, 0.01, M, Z, OMEGA)
    for L in ([0.0, 0.0], [1.0, 2.0], [5.0, -3.0]):
        assert not feed.update(np.array(L), False, DT).any()
        assert not feed.dcm_offset.any()

