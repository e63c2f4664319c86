"""A swing re-timed in the air (sim/robot/swing.py, Swing.retime): it lands at rest
on its target at the new time, and neither the foot's position nor its velocity jumps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushsim.sim.robot.swing import Swing, SwingParams

DT = 0.002


def _fly(t_retime: float | None, t1_new: float, t1: float = 0.5, until: float = 1.0):
    """Positions (x, y, z) per tick of a swing from 0 to 0.3 m, re-timed at t_retime."""
    sw = Swing(np.zeros(3), 0.0, t1)
    target = np.array([0.3, 0.05, 0.0])
    out, phases = [], []
    for k in range(int(round(until / DT))):
        t = k * DT
        if t_retime is not None and abs(t - t_retime) < 1e-9:
            sw.retime(t, t1_new)
        p, z = sw.step(t, target, DT)
        out.append((p[0], p[1], z))
        phases.append(sw.phase(t + DT)[0])
    return sw, np.array(out), np.array(phases), target


@pytest.mark.parametrize("t_retime, t1_new", [(0.2, 0.35), (0.2, 0.7), (0.05, 0.3),
                                              (0.4, 0.45), (0.3, 1.0)])
def test_a_retimed_swing_lands_on_time_without_a_jump(t_retime, t1_new):
    sw, path, phases, target = _fly(t_retime, t1_new)
    land = int(round(t1_new / DT)) - 1  # the tick that ends at t1_new
    np.testing.assert_allclose(path[land, :2], target[:2], atol=1e-9)
    assert path[land, 2] == pytest.approx(0.0, abs=1e-9)
    assert np.all(sw.v == 0.0)
    assert np.all(np.diff(phases) >= -1e-12) and phases[land] == pytest.approx(1.0)
    # no jump: the velocity (finite differences) changes across the re-time by no more
    # than it does from one tick to the next anywhere else in the swing
    vel = np.diff(path, axis=0) / DT
    k = int(round(t_retime / DT))
    jump = np.abs(vel[k] - vel[k - 1])
    change = np.abs(np.diff(vel[: land - 1], axis=0))
    elsewhere = np.delete(change, range(k - 3, k + 3), axis=0)
    assert np.all(jump <= elsewhere.max(axis=0) + 1e-9)
    assert path[:, 2].max() <= SwingParams().height + 1e-9


def test_without_a_retime_the_height_is_the_closed_form():
    sw = Swing(np.zeros(3), 0.0, 0.5)
    for k in range(250):
        t = k * DT
        _, z = sw.step(t, np.array([0.2, 0.0, 0.0]), DT)
        s = min(max((t + DT) / 0.5, 0.0), 1.0)
        assert z == SwingParams().height * math.sin(math.pi * s) ** 2


def test_a_retime_must_land_after_it():
    sw = Swing(np.zeros(3), 0.0, 0.5)
    with pytest.raises(ValueError, match="must land after"):
        sw.retime(0.3, 0.3)
