"""The leg's reach at touch-down (pushsim.planner.qp.Legs): the landing within one
leg's reach of the swing hip where the CoM will be when the foot lands."""

from __future__ import annotations

import math

import numpy as np
from qp_checks import refreshed_and_fresh

from pushsim.planner.gait import Timing
from pushsim.planner.planner import Options, Planner, Request, _matrix_key
from pushsim.planner.qp import assemble, structure_key
from pushsim.planner.support import Foot
from pushsim.stabilizer.laws import LipState, lip_step

OMEGA = math.sqrt(9.81 / 0.871)
LEFT, RIGHT = Foot(0.0, 0.09), Foot(0.0, -0.09)
LEG, HIP = 0.249, 0.09  # this robot's (pushsim.sim.robot.step_region)
KINEMATIC = dict(max_reach=2 * LEG, reach_center=0.18)
T_LATE = 1.5  # step 0's swing (right stance, left swings) lands at 1.75 s


def _pushed(v: float) -> Request:
    """0.25 s before step 0 lands, the CoM 5 cm ahead of the stance ankle moving forward at v."""
    com = np.array([0.05, -0.04])
    return Request(T_LATE, com + np.array([v, 0.0]) / OMEGA, np.array([[0.0, -0.05], [0, 0],
                                                                       [0, 0]]),
                   LEFT, RIGHT, com=com)


def _com_at(plan, req: Request, t1: float, dt: float = 1e-4) -> np.ndarray:
    """The desired model's CoM at t1, integrated through the plan's ZMP (independent rows)."""
    state = LipState(np.asarray(req.com, float), OMEGA * (req.xi - req.com))
    n = round((t1 - req.t) / dt)
    h = (t1 - req.t) / n
    for k in range(n):
        t = req.t + (k + 0.5) * h
        p = plan.zmp(t) + np.asarray(req.virt) * math.exp(-req.virt_rate * (t - req.t))
        state = lip_step(state, p, h, OMEGA)
    return state.x


def _hip_gap(plan, req: Request) -> float:
    """How far past the leg's octagon about its hip the swing foot (left) is at touch-down
    [m] (stance yaw 0)."""
    step = plan.footsteps[0]
    hip = _com_at(plan, req, step.t_land) + np.array([0.0, HIP])
    rel = step.foot.xy - hip
    normals = [(math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)) for k in range(8)]
    return max(float(np.dot(n, rel)) for n in normals) - LEG * math.cos(math.pi / 8)


def test_a_forward_push_lands_within_the_legs_reach_of_the_hip():
    """Without the rows the kinematic region's landing (its front edge, 0.46 m) is 2 cm past
    the leg's reach at touch-down (the CoM lags behind); with them it is within, by the CoM
    integrated through the plan."""
    req = _pushed(0.6)
    free = Planner(Timing(), Options(OMEGA, **KINEMATIC)).plan(req)
    bounded = Planner(Timing(), Options(OMEGA, **KINEMATIC, leg_reach=LEG,
                                        hip_offset=HIP)).plan(req)
    assert free.status == "solved" and bounded.status == "solved"
    assert _hip_gap(free, req) > 0.015
    assert _hip_gap(bounded, req) <= 2e-4  # the CoM integrated at 0.1 ms against the rows
    assert bounded.footsteps[0].foot.x < free.footsteps[0].foot.x


def test_no_com_no_rows():
    """A request without the CoM (older callers) plans the region alone."""
    planner = Planner(Timing(), Options(OMEGA, **KINEMATIC, leg_reach=LEG, hip_offset=HIP))
    with_com = planner.build(_pushed(0.5)).problem
    without = planner.build(_pushed(0.5)._replace(com=None)).problem
    assert with_com.com_free is not None and without.com_free is None
    assert structure_key(with_com) != structure_key(without)
    assert [c.moves for c in with_com.legs.checks] == [True]  # the landing at touch-down
    assert len(assemble(with_com).l) == len(assemble(without).l) + 8


def test_refreshed_qp_with_the_legs_rows_equals_a_fresh_one():
    """The cached-matrices path recomputes the rows' bounds as the state moves."""
    planner = Planner(Timing(), Options(OMEGA, **KINEMATIC, leg_reach=LEG, hip_offset=HIP))
    a = planner.build(_pushed(0.5)).problem
    b = a._replace(xi0=a.xi0 + np.array([0.03, -0.01]),
                   com_free=tuple(f + 0.02 for f in a.com_free))
    assert _matrix_key(a) == _matrix_key(b)
    refreshed_and_fresh(a, b)


def test_a_reach_no_zmp_can_meet_falls_back_to_the_relaxed_plan_without_it():
    """The swing can only land 0.45 m ahead, the CoM at rest over the stance foot 0.1 s
    before: no ZMP brings the hip within the leg's 0.25 m. The relaxed QP drops the rows
    instead of failing, and still lands where the swing can."""
    com = np.array([0.0, -0.05])
    box = (np.array([0.45, 0.05]), np.array([0.47, 0.15]))
    req = Request(1.65, com.copy(), np.array([[0.0, -0.06], [0, 0], [0, 0]]), LEFT, RIGHT,
                  swing_box=box, com=com)
    planner = Planner(Timing(), Options(OMEGA, **KINEMATIC, leg_reach=LEG, hip_offset=HIP))
    assert planner.build(req).problem.com_free is not None
    plan = planner.plan(req)
    assert plan.status == "relaxed"
    land = plan.footsteps[0].foot
    assert 0.45 - 1e-6 <= land.x <= 0.47 + 1e-6
    assert _hip_gap(plan, req) > 0.1  # the rows are what was dropped
