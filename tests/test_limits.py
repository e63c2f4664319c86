"""Physical push limits (planner/limits.py) against the closed forms' table, LIP integration and
an explicit ZMP plan (any direction and phase)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from pushsim.planner.gait import LEFT, RIGHT, Timing
from pushsim.planner.limits import (
    capture_region,
    forward_push_limits,
    gait_bounds,
    gait_pieces,
    half_sine_factor,
    minkowski,
    ray_exit,
)
from pushsim.planner.support import Foot, distance_outside, hull_vertices
from pushsim.stabilizer.laws import LipState, lip_step

OMEGA_085 = math.sqrt(9.81 / 0.85)


def test_design_table():
    lim = forward_push_limits(85.0, OMEGA_085, 0.14, 0.4, 0.5, 0.75)
    assert lim.no_step == pytest.approx(40.4, abs=0.05)
    assert lim.steps == pytest.approx(63.4, abs=0.05)
    assert lim.delta_v(85.0)[0] == pytest.approx(0.475, abs=0.005)


def _captured(impulse: float, steps: int, omega: float = OMEGA_085) -> bool:
    """LIP after a kick at single-support start: ZMP at the toe, steps of 0.4 m at fixed times."""
    s = LipState(np.zeros(2), np.array([impulse / 85.0, 0.0]))
    toe, dt, t, landed = 0.14, 1e-3, 0.0, 0
    for _ in range(int(6.0 / dt)):
        if landed < steps and t >= 0.5 + 0.75 * landed - 1e-12:
            toe += 0.4
            landed += 1
        s = lip_step(s, np.array([toe, 0.0]), dt, omega)
        t += dt
        if s.dcm(omega)[0] - toe > 0.5:
            return False
    return s.dcm(omega)[0] <= toe + 1e-6


@pytest.mark.parametrize("which, steps", [("no_step", 0), ("one_step", 1), ("steps", 8)])
def test_limits_against_integration(which, steps):
    lim = getattr(forward_push_limits(85.0, OMEGA_085, 0.14, 0.4, 0.5, 0.75), which)
    assert _captured(0.995 * lim, steps)
    assert not _captured(1.005 * lim, steps)


def test_half_sine_factor_against_quadrature():
    omega, d = 3.36, 0.05
    num, _ = quad(lambda s: math.sin(math.pi * s / d) * math.exp(-omega * s), 0, d)
    assert half_sine_factor(d, omega) == pytest.approx(num / (2 * d / math.pi), rel=1e-10)


@pytest.mark.parametrize("d", [0.05, 0.4])
def test_constant_factor_against_quadrature_and_the_dcm_it_moves(d):
    """The constant profile's factor: quadrature, and the DCM of a LIP integrated under a
    constant force with the ZMP held at the origin (xi' = omega (xi - p) + F / (m omega))."""
    from pushsim.planner.limits import constant_factor, push_factor

    omega, m, f0 = 3.36, 85.0, 100.0
    num, _ = quad(lambda s: math.exp(-omega * s), 0, d)
    assert constant_factor(d, omega) == pytest.approx(num / d, rel=1e-10)
    assert push_factor(d, omega, "constant") == constant_factor(d, omega)
    assert push_factor(d, omega) == half_sine_factor(d, omega)
    n = 20000
    h, xi = d / n, 0.0
    for _ in range(n):  # midpoint rule on the DCM, exact to O(h^2)
        mid = xi + 0.5 * h * (omega * xi + f0 / (m * omega))
        xi += h * (omega * mid + f0 / (m * omega))
    # seen from the push's start, the DCM moved by xi e^(-omega d); a kick gives J / (m omega)
    assert xi * math.exp(-omega * d) == pytest.approx(
        constant_factor(d, omega) * f0 * d / (m * omega), rel=1e-6)


# --- any direction and phase: gait_bounds against an explicit ZMP plan ------------------



def _plan(omega, supports, changes, target):
    """A ZMP in each support and a change in each region whose capture point is ``target``
    (an LP), or None when there is none."""
    from scipy.optimize import linprog

    blocks = [(math.exp(-omega * s.t0) - (0 if math.isinf(s.t1) else math.exp(-omega * s.t1)),
               s.polygon) for s in supports] + [(math.exp(-omega * c.t), c.region)
                                                for c in changes]
    n = sum(len(v) for _, v in blocks)
    a_eq = np.zeros((2 + len(blocks), n))
    col = 0
    for i, (w, verts) in enumerate(blocks):
        a_eq[:2, col:col + len(verts)] = w * np.asarray(verts).T
        a_eq[2 + i, col:col + len(verts)] = 1.0
        col += len(verts)
    b_eq = np.r_[target, np.ones(len(blocks))]
    res = linprog(np.zeros(n), A_eq=a_eq, b_eq=b_eq, bounds=(0, None), method="highs")
    if res.status != 0:
        return None
    out, col = [], 0
    for _, verts in blocks:
        out.append(res.x[col:col + len(verts)] @ np.asarray(verts))
        col += len(verts)
    return out[:len(supports)], out[len(supports):]


@pytest.mark.parametrize("phase_offset", [0.125, 0.25, 0.5])  # ds, ss start, ss middle
@pytest.mark.parametrize("angle", [0.0, 60.0, 90.0, 180.0, 270.0])
def test_gait_bounds_against_an_explicit_zmp_plan(phase_offset, angle):
    """Just inside the bound a ZMP plan within the supports (and changes within the
    planner's regions) captures the pushed DCM: the LIP integrated with it stays bounded,
    and its capture point, by quadrature, is the pushed DCM. Just outside there is none."""
    timing = Timing(1.0, 0.75, 0.25, LEFT, None)
    feet = {LEFT: Foot(0.0, 0.09), RIGHT: Foot(0.0, -0.09)}
    t = 1.0 + 4 * 0.75 + phase_offset
    xi0 = np.array([0.01, -0.05])
    u = np.array([math.cos(math.radians(angle)), math.sin(math.radians(angle))])
    lim = gait_bounds(85.0, OMEGA_085, timing, t, feet, xi0, u)
    supports, changes = gait_pieces(timing, t, feet)
    for which, ch in (("no_step", ()), ("steps", changes)):
        bound = getattr(lim, which)
        inside = xi0 + 0.995 * bound / (85.0 * OMEGA_085) * u
        outside = xi0 + 1.005 * bound / (85.0 * OMEGA_085) * u
        assert _plan(OMEGA_085, supports, ch, outside) is None
        zmps, moves = _plan(OMEGA_085, supports, ch, inside)
        shift = lambda s: sum((d for c, d in zip(ch, moves, strict=True) if c.t <= s),  # noqa: E731
                              np.zeros(2))
        pieces = [(sp.t0, sp.t1, z) for sp, z in zip(supports, zmps, strict=True)]

        def p_at(s):
            for t0, t1, z in pieces:
                if t0 <= s < t1:
                    return z + shift(s)
            return pieces[-1][2] + shift(s)

        def capture_point(t0: float) -> np.ndarray:
            """omega int_t0^inf e^(-omega (s - t0)) p(s) ds, by quadrature (plan to 12 s)."""
            edges = sorted({t0, *(max(t0, e) for sp in supports for e in (sp.t0, sp.t1)
                                  if math.isfinite(e)), *(c.t for c in ch if c.t > t0), 12.0})
            return np.array([sum(OMEGA_085 * quad(
                lambda s, k=k: math.exp(-OMEGA_085 * (s - t0)) * p_at(s)[k], a, b)[0]
                for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a)
                for k in (0, 1)])

        np.testing.assert_allclose(capture_point(0.0), inside, atol=1e-6)
        s = LipState(inside.copy(), np.zeros(2))  # x = xi with v = 0: only the DCM matters
        dt = 1e-3
        for k in range(int(1.5 / dt)):
            s = lip_step(s, p_at(k * dt), dt, OMEGA_085)
        # integrated 1.5 s along the plan, the DCM is still the capture point of what is
        # left of it: it stays on a bounded path (an error would have grown 150-fold)
        np.testing.assert_allclose(s.dcm(OMEGA_085), capture_point(1.5), atol=1e-3)


def test_minkowski_and_ray_exit():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    both = minkowski(square, 0.5 * square)
    assert ray_exit([0.0, 0.0], [1.0, 0.0], both) == pytest.approx(1.5)
    assert ray_exit([2.0, 2.0], [1.0, 0.0], both) == 0.0
    region = capture_region(1.0, [], [])
    np.testing.assert_array_equal(region, np.zeros((1, 2)))


def test_minkowski_is_the_hull_of_all_vertex_sums():
    """The edge-angle walk against its definition, the hull of every sum of one vertex of
    each polygon: random polygons, scaled soles with parallel edges, a point, a segment,
    a polygon given out of order and one a nanometre wide."""
    rng = np.random.default_rng(7)
    sole = np.array([[-0.08, -0.15], [0.14, -0.15], [0.14, 0.15], [-0.08, 0.15]])
    for k in range(300):
        polys = [hull_vertices(rng.normal(size=(rng.integers(3, 9), 2)) * rng.uniform(1e-3, 1))
                 for _ in range(rng.integers(1, 4))]
        polys += [w * sole + 0.1 * rng.normal(size=2) for w in rng.uniform(0.0, 1.0, 3)]
        polys += [1e-9 * sole, rng.normal(size=(1, 2)), rng.normal(size=(2, 2))]
        if k % 3 == 0:
            polys.append(rng.normal(size=(6, 2)))  # any order: its hull
        want = np.zeros((1, 2))
        for p in polys:
            want = hull_vertices((want[:, None, :] + np.asarray(p)[None, :, :]).reshape(-1, 2))
        got = minkowski(*polys)
        assert max(distance_outside(p, got) for p in want) < 1e-9
        assert max(distance_outside(p, want) for p in got) < 1e-9


@pytest.mark.parametrize(("swing", "double_support"), [(0.3, 0.1), (0.35, 0.25)])
def test_the_timing_bounds_are_the_closed_forms_on_a_faster_clock(swing, double_support):
    """Forward at the start of single support walking on the spot: with every step from the
    one in force re-timed to ``swing`` and ``double_support``, the bounds of
    limits.timing_bounds are forward_push_limits's for that clock, with the step L the
    region's forward reach at the gait's width; and never below the fixed clock's."""
    from pushsim.planner.limits import forward_push_limits, gait_bounds, step_region, timing_bounds
    from pushsim.planner.support import Foot
    from pushsim.sim.experiments.capability import base_scenario
    from pushsim.sim.experiments.probe import LipSnapshot
    from pushsim.sim.plants.lip import LipParams

    omega = LipParams().omega
    base, t = base_scenario()
    snap = LipSnapshot(base.replace(push=[]), "full", t)
    xi0, feet, _ = snap.state()
    u = np.array([1.0, 0.0])
    got = timing_bounds(85.0, omega, snap.timing, t, feet, xi0, u, [swing], [double_support],
                        following=30)
    reach = float((step_region(Foot(0, 0, 0), 1, Foot(0, 0.18, 0)) + [0, 0.18])[:, 0].max())
    closed = forward_push_limits(85.0, omega, 0.14, reach, swing, swing + double_support)
    assert got.one_step == pytest.approx(closed.one_step, rel=1e-3)
    assert got.steps == pytest.approx(closed.steps, rel=2e-3)
    fixed = gait_bounds(85.0, omega, snap.timing, t, feet, xi0, u)
    assert all(a >= b - 1e-9 for a, b in zip(got, fixed, strict=True))
    assert got.steps > 1.2 * fixed.steps  # the faster clock is what pays
