"""A landed foot that carries nothing in its double support seeks the ground, and a landed
foot's levelled height returns to the floor's (pushsim.stabilizer.ground.GroundSeek)."""

from __future__ import annotations

import pytest

from pushsim.planner.gait import LEFT, RIGHT
from pushsim.stabilizer.ground import GroundSeek

DT = 0.002
WEIGHT = 85.0 * 9.81
MIN_LOAD = 0.05 * WEIGHT
MAX_DEPTH = 0.03
DECAY = 0.1


def _seek(speed: float = 0.1) -> GroundSeek:
    return GroundSeek(speed, MIN_LOAD, MAX_DEPTH, DECAY)


def test_an_unloaded_landed_foot_is_lowered_and_stops_when_loaded():
    g = _seek()
    for _ in range(25):  # 50 ms unloaded: 5 mm at 0.1 m/s
        g.stance(LEFT, True, 0.0, DT)
    assert g.depth[LEFT] == pytest.approx(0.005)
    depth = g.depth[LEFT]
    for _ in range(25):  # it found the ground: the depth is kept
        g.stance(LEFT, True, 2 * MIN_LOAD, DT)
    assert g.depth[LEFT] == depth


def test_the_foot_about_to_lift_and_a_loaded_landing_are_left_alone():
    g = _seek()
    for _ in range(50):
        g.stance(RIGHT, False, 0.0, DT)  # lifts at the end of this double support
        g.stance(LEFT, True, 0.5 * WEIGHT, DT)  # landed and loaded
    assert g.depth == {LEFT: 0.0, RIGHT: 0.0}


def test_the_depth_is_bounded_and_returns_after_the_double_support():
    g = _seek()
    for _ in range(1000):  # 2 s unloaded would be 0.2 m
        g.stance(LEFT, True, 0.0, DT)
    assert g.depth[LEFT] == pytest.approx(MAX_DEPTH)
    for _ in range(int(1.0 / DT)):  # not receiving: back to the floor (10 time constants)
        g.stance(LEFT, False, WEIGHT, DT)
    assert g.depth[LEFT] < MAX_DEPTH * 1e-3


def test_off_it_never_moves_a_foot():
    g = _seek(speed=0.0)
    for _ in range(100):
        g.stance(LEFT, True, 0.0, DT)
    assert g.depth[LEFT] == 0.0


def test_a_levelled_landing_height_decays_with_its_time_constant():
    g = _seek(speed=0.0)  # the height decays whether or not the ground is sought
    g.touch(RIGHT, 0.004)
    n = int(round(DECAY / DT))
    for _ in range(n):
        g.stance(RIGHT, False, WEIGHT, DT)
    # a discrete first-order lag: (1 - dt / (T + dt))^(T / dt), close to 1/e
    assert g.landed[RIGHT] == pytest.approx(0.004 * (1 - DT / (DECAY + DT)) ** n, rel=1e-12)
    assert 0.35 < g.landed[RIGHT] / 0.004 < 0.38
    assert g.landed[LEFT] == 0.0
