"""A walker re-timed mid-step (sim/robot/walker.py, Walker.retime): the clock, the
swing, the planner and the touch-down follow the new time, and nothing jumps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushsim.planner.gait import Timing
from pushsim.planner.planner import Options
from pushsim.sim.robot.walker import Walker

OMEGA = math.sqrt(9.81 / 0.871)
DT = 1e-3


def _walk(until: float, retime_at: float | None = None, lengths=(0.35, 0.15)):
    """Walk in place (8 steps) on the desired model alone; re-time at ``retime_at``."""
    w = Walker(Timing(steps=8), Options(OMEGA), OMEGA)
    refs, swing, touch = [], [], []
    for k in range(int(round(until / DT))):
        t = k * DT
        if retime_at is not None and abs(t - retime_at) < 1e-9:
            w.retime(t, *lengths)
        before = w.steps_taken
        refs.append(w.tick(t).copy())
        if w.steps_taken != before:
            touch.append(t)
        w.advance(np.zeros(2), DT)
        swing.append(np.nan * np.zeros(4) if w.swing_out is None else
                     np.r_[w.swing_out[0], w.swing_out[1]])
    return w, np.array(refs), np.array(swing), touch


@pytest.mark.slow
@pytest.mark.parametrize("t_retime", [2.65, 3.0])
def test_a_retimed_step_lands_then(t_retime):
    """Step 2's single support (2.75-3.25 s nominal) cut to 0.35 s, re-timed in its
    double support (2.65 s) or in the air (3.0 s), and step 3's double support to 0.15 s:
    the foot lands at 3.1 s, every later touch-down comes 0.25 s early, the plans are all
    solved, the planner plans on the new clock, and neither the ZMP reference nor the
    swing foot jumps."""
    nominal = _walk(8.0)
    w, refs, swing, touch = _walk(8.0, retime_at=t_retime)
    assert touch[:2] == nominal[3][:2]
    assert touch[2] == pytest.approx(3.1)
    np.testing.assert_allclose(touch[3:], np.array(nominal[3][3:len(touch)]) - 0.25,
                               atol=1e-9)
    assert len(touch) == len(nominal[3]) == 8
    assert all(r.status == "solved" for r in w.replans)
    assert w.timing.retimes and w.planner.timing == w.timing
    lands = [f.t_land for t, p in w.plans if t_retime < t < 3.05 for f in p.footsteps
             if f.step == 2]
    assert lands and lands == pytest.approx([3.1] * len(lands))
    step = np.linalg.norm(np.diff(refs, axis=0), axis=1)
    k = int(round(t_retime / DT))
    assert step[k - 5: k + 5].max() <= 2.0 * step[: k - 5].max()  # the ZMP does not jump
    # the foot in the air: second differences below 150 m/s² (a 1 mm jump would be 1000)
    moving = ~np.isnan(swing[:, 0])
    both = moving[2:] & moving[1:-1] & moving[:-2]
    accel = np.abs(np.diff(swing[:, [0, 1, 3]], n=2, axis=0))[both] / DT**2
    assert accel.max() < 150.0


def test_retiming_refuses_what_has_passed_and_standing():
    w, *_ = _walk(3.0)
    with pytest.raises(ValueError, match="before then"):
        w.retime(3.0, 0.2, 0.2)  # single support 2.75-2.95 would have ended
    w0 = Walker(Timing(steps=8), Options(OMEGA), OMEGA)
    w0.tick(0.5)
    with pytest.raises(ValueError, match="no step"):
        w0.retime(0.5, 0.4, 0.2)
