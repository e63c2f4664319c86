"""A landed foot that carries nothing in its double support seeks the ground
(pushsim.sim.robot.controller.Controller._seek_ground)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from pushsim.planner.gait import LEFT, RIGHT, Phase
from pushsim.sim.robot.controller import SEEK_LOAD, SEEK_MAX, Controller, G, WholeBodyParams

DT = 0.002
MASS = 85.0
DS = Phase("ds", 5, 4.75, 5.0, LEFT)  # the weight moves onto the left foot
SS = Phase("ss", 5, 5.0, 5.5, LEFT)


def _controller(speed: float = 0.1) -> SimpleNamespace:
    return SimpleNamespace(params=WholeBodyParams(ground_seek=speed),
                           ik=SimpleNamespace(mass=MASS), _seek={LEFT: 0.0, RIGHT: 0.0})


def test_an_unloaded_landed_foot_is_lowered_and_stops_when_loaded():
    ctl = _controller()
    for _ in range(25):  # 50 ms unloaded: 5 mm at 0.1 m/s
        Controller._seek_ground(ctl, LEFT, DS, 0.0, DT)
    assert ctl._seek[LEFT] == pytest.approx(0.005)
    depth = ctl._seek[LEFT]
    for _ in range(25):  # it found the ground: the depth is kept
        Controller._seek_ground(ctl, LEFT, DS, 2 * SEEK_LOAD * MASS * G, DT)
    assert ctl._seek[LEFT] == depth


def test_the_foot_about_to_lift_and_a_loaded_landing_are_left_alone():
    ctl = _controller()
    for _ in range(50):
        Controller._seek_ground(ctl, RIGHT, DS, 0.0, DT)  # lifts at the end of this ds
        Controller._seek_ground(ctl, LEFT, DS, 0.5 * MASS * G, DT)  # landed and loaded
    assert ctl._seek == {LEFT: 0.0, RIGHT: 0.0}


def test_the_depth_is_bounded_and_returns_after_the_double_support():
    ctl = _controller()
    for _ in range(1000):  # 2 s unloaded would be 0.2 m
        Controller._seek_ground(ctl, LEFT, DS, 0.0, DT)
    assert ctl._seek[LEFT] == pytest.approx(SEEK_MAX)
    for _ in range(int(1.0 / DT)):  # single support: back to the floor (10 time constants)
        Controller._seek_ground(ctl, LEFT, SS, MASS * G, DT)
    assert ctl._seek[LEFT] < SEEK_MAX * 1e-3


def test_off_it_never_moves_a_foot():
    ctl = _controller(speed=0.0)
    for _ in range(100):
        Controller._seek_ground(ctl, LEFT, DS, 0.0, DT)
    assert ctl._seek[LEFT] == 0.0
