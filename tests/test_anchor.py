"""Which foot anchors the CoM estimate (pushsim.sim.robot.estimator.anchor_weights)."""

from __future__ import annotations

from pushsim.planner.gait import LEFT, RIGHT, Phase
from pushsim.sim.robot.estimator import anchor_weights


def test_the_estimate_is_anchored_on_the_stance_foot_or_by_load():
    assert anchor_weights(Phase("ss", 3, 3.0, 3.5, LEFT), 10.0, 800.0) == [1.0, 0.0]
    assert anchor_weights(Phase("ss", 4, 3.0, 3.5, RIGHT), 800.0, 0.0) == [0.0, 1.0]
    assert anchor_weights(Phase("ds", 4, 2.75, 3.0, LEFT), 600.0, 200.0) == [600.0, 200.0]
    assert anchor_weights(Phase("ds", 4, 2.75, 3.0, LEFT), 0.3, 0.2) == [0.5, 0.5]  # airborne
