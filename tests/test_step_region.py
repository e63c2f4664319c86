"""The step region from the robot's legs (pushsim.sim.robot.step_region): its geometry from
the model, the IK reaching its edge at the gait's height, and the planner's rows and the
bounds' polygon agreeing on it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushsim.planner.limits import step_region
from pushsim.planner.qp import Landing, S, _landing_rows
from pushsim.planner.support import Foot
from pushsim.sim.config.gait import options_of, step_limits
from pushsim.sim.config.scenario import load_scenario
from pushsim.sim.config.strategy import apply
from pushsim.sim.robot.step_region import KNEE_MIN, step_reach


def test_the_region_is_the_legs_reach_from_the_model():
    r = step_reach()
    assert (r.thigh, r.shin, r.spacing) == pytest.approx((0.40, 0.38, 0.18), abs=1e-6)
    d = math.sqrt(r.thigh ** 2 + r.shin ** 2 + 2 * r.thigh * r.shin * math.cos(KNEE_MIN))
    assert r.reach == pytest.approx(math.sqrt(d * d - r.drop ** 2))
    assert 0.45 < r.max_reach < 0.55 and r.center == r.spacing
    # the hip roll and pitch a leg needs at the edge are inside the model's ranges
    from pushsim.sim.robot.model import load_model

    model = load_model(scene=False)
    lean = math.atan2(r.reach, r.drop)
    for side in ("left", "right"):
        for j in ("hip_roll", "hip_pitch"):
            lo, hi = model.joint(f"{side}_{j}").range
            assert lo < -lean and lean < hi, (side, j, lean, lo, hi)


def _vertices(side: int) -> np.ndarray:
    """The kinematic region's corners (landing minus stance ankle), stance frame."""
    stance = Foot(0.0, 0.0, 0.0)
    nominal = Foot(0.0, side * 0.18, 0.0)
    op = options_of(apply(load_scenario("walk_in_place"), "all")[0], 3.36)
    d = step_region(stance, side, nominal, op.max_reach, op.min_lateral, op.reach_center)
    return d + nominal.xy


@pytest.mark.parametrize("side", [1, -1])
def test_the_qp_rows_and_the_bounds_polygon_are_the_same_region(side):
    """Every corner of limits.step_region meets the QP's landing rows; 1 cm out, not."""
    op = options_of(apply(load_scenario("walk_in_place"), "all")[0], 3.36)
    nominal = np.array([0.05, side * 0.2])
    land = Landing(nominal, np.zeros(2), 0.0, float(side), op.max_reach, op.min_lateral,
                   center=op.reach_center)
    g, h = _landing_rows(land)
    corners = _vertices(side)
    mid = corners.mean(axis=0)
    assert len(corners) >= 6
    for c in corners:
        for point, inside in ((c, True), (c + 0.01 * (c - mid) / np.linalg.norm(c - mid), False)):
            d = point - nominal  # the change, as w_f = [x+, y+, x-, y-]
            w_f = np.r_[np.maximum(d, 0.0), np.maximum(-d, 0.0)]
            assert np.allclose(S @ w_f, d)
            slack = h[:10] - g[:10] @ w_f
            assert bool(slack.min() >= -1e-9) is inside, (c, inside, slack.min())


def test_the_bounds_use_the_strategys_region():
    sc = load_scenario("walk_in_place")
    assert step_limits(apply(sc, "full")[0]) == {"max_reach": 0.4, "min_lateral": 0.16,
                                                 "center": 0.0}
    r = step_reach()
    assert step_limits(apply(sc, "all")[0]) == {"max_reach": r.max_reach, "min_lateral": 0.16,
                                                "center": r.center}
    assert step_limits(apply(sc, "reach")[0])["max_reach"] == r.max_reach


@pytest.mark.slow
def test_the_ik_reaches_the_regions_edge_at_the_gaits_height_and_not_far_beyond():
    """At each corner (right foot stance, left landing) the IK puts both soles on their
    targets with the CoM at its height and the pelvis at its home height; 30 % beyond,
    it has to drop the pelvis (and lift the arms to keep the CoM up): the legs end there."""
    from pushsim.sim.robot.ik import DT_IK, WholeBodyIK

    stance = np.array([0.0, -0.09])

    def reach(landing: np.ndarray) -> tuple[float, float, float, float]:
        ik = WholeBodyIK()
        pelvis0 = float(ik.cfg.data.xpos[ik.model.body("pelvis").id][2])
        feet = {"left": (np.r_[landing, 0.0], 0.0, 0.0, 0.0),
                "right": (np.r_[stance, 0.0], 0.0, 0.0, 0.0)}
        for _ in range(800):
            ik.solve(0.5 * (landing + stance), feet, 0.0, DT_IK)
        m, q = ik.model, ik.cfg.q
        knee = min(q[m.jnt_qposadr[m.joint(f"{s}_knee").id]] for s in ("left", "right"))
        drop = pelvis0 - float(ik.cfg.data.xpos[m.body("pelvis").id][2])
        return max(ik.errors["left"], ik.errors["right"]), \
            ik.com_height - ik.com_position()[2], drop, knee

    corners = _vertices(1)
    centre = np.array([0.0, step_reach().center])
    far = [c for c in corners if c[1] > 0.3 or abs(c[0]) > 0.3]  # the reach's own corners
    assert len(far) >= 4
    for c in far:
        foot, com_dz, drop, knee = reach(stance + c)
        assert foot < 1e-3 and abs(com_dz) < 1e-3 and abs(drop) < 3e-3, (c, foot, com_dz, drop)
        assert knee > 0.2, (c, knee)
        _, _, drop, _ = reach(stance + centre + 1.3 * (c - centre))
        assert drop > 0.01, (c, drop)
