"""Stabilizer laws (36)-(38): pole placement, saturation, virtual ZMP, exact LIP step."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pushsim.planner.planner import _virtual_xi
from pushsim.planner.support import Foot, Sole, polygon
from pushsim.stabilizer.laws import (
    Gains,
    LipState,
    handover_pole,
    lip_step,
    momentum_accel,
    momentum_dcm_offset,
    momentum_velocity,
    stabilize,
)

OMEGA = math.sqrt(9.81 / 0.871)


@pytest.mark.parametrize("alpha", [None, 1.0, 8.0])
def test_gains_place_the_poles(alpha):
    g = Gains.from_poles(OMEGA, alpha)
    # e'' = omega^2 (e - dp), dp = k_x e + k_v e'  ->  s^2 + omega^2 k_v s + omega^2 (k_x - 1)
    poles = np.sort(np.roots([1.0, OMEGA**2 * g.k_v, OMEGA**2 * (g.k_x - 1.0)]).real)
    want = np.sort([-OMEGA, -(OMEGA if alpha is None else alpha)])
    np.testing.assert_allclose(poles, want, rtol=1e-6)


def test_unstable_second_pole_is_refused():
    with pytest.raises(ValueError, match="alpha > 0"):
        Gains.from_poles(OMEGA, -1.0)


def test_lip_step_matches_integration():
    s = LipState(np.array([0.01, -0.02]), np.array([0.3, 0.1]))
    p, a = np.array([0.05, 0.0]), np.array([2.0, -1.0])
    exact = lip_step(s, p, 0.2, OMEGA, a)
    sol = solve_ivp(lambda t, y: [y[2], y[3], *(OMEGA**2 * (y[:2] - p) + a)], (0, 0.2),
                    [*s.x, *s.v], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.r_[exact.x, exact.v], sol.y[:, -1], atol=1e-9)


def test_saturation_and_virtual_zmp_split_the_demand():
    poly = polygon((Foot(0.0, -0.09),), Sole())
    g = Gains.from_poles(OMEGA)
    out = stabilize(g, np.array([-0.3, 0.0]), np.zeros(2), np.array([0.0, -0.09]), poly)
    assert out.modified[0] == pytest.approx(0.14)  # the toe
    np.testing.assert_allclose(out.lim + (-out.virt), out.stab)  # (37)
    inside = stabilize(g, np.array([-0.01, 0.0]), np.zeros(2), np.array([0.0, -0.09]), poly)
    assert np.all(inside.virt == 0.0)


def test_error_dcm_decays_at_alpha_even_when_saturated():
    """With (37) the error obeys its linear law whatever the sole clips (stabilizer docstring)."""
    g = Gains.from_poles(OMEGA)
    poly = polygon((Foot(0.0, 0.0),), Sole())
    act = LipState(np.zeros(2), np.array([0.5, 0.0]))  # a kick: the toe cannot absorb it alone
    des = LipState(np.zeros(2), np.zeros(2))
    dt, errs = 1e-4, []  # the law is continuous; at 1 ms the zero-order hold adds 0.5 %
    saturated = False
    for _ in range(8000):
        out = stabilize(g, des.x - act.x, des.v - act.v, np.zeros(2), poly)
        saturated |= bool(np.any(out.virt != 0))
        act = lip_step(act, out.modified, dt, OMEGA)
        des = lip_step(des, out.virt, dt, OMEGA)
        errs.append((act.dcm(OMEGA) - des.dcm(OMEGA))[0])
    assert saturated
    errs = np.array(errs)
    np.testing.assert_allclose(errs[5000] / errs[1000], math.exp(-g.alpha * 0.4), rtol=1e-3)


def test_virtual_prediction_closed_form():
    v0, rate, T = np.array([0.02, -0.01]), 3.0, 1.4
    s = np.linspace(0, T, 20001)
    f = np.exp(-OMEGA * s) * np.exp(-rate * s)
    num = -OMEGA * np.trapezoid(f, s) * v0
    np.testing.assert_allclose(_virtual_xi(v0, rate, T, OMEGA), num, rtol=1e-7)


def test_handover_pole_leaves_the_stated_share_unseen_at_the_landing():
    """alpha = handover / time left, within [omega, alpha_max]: an error handed over at
    that rate is e^-handover unseen when the foot lands (integrated, not assumed)."""
    omega, amax = 3.36, 8.0
    assert handover_pole(omega, math.inf, 1.0, amax) == omega  # standing: the slow pole
    assert handover_pole(omega, 0.6, 1.0, amax) == omega  # time enough
    assert handover_pole(omega, 0.01, 1.0, amax) == amax  # capped
    t_left = 0.2
    a = handover_pole(omega, t_left, 1.0, amax)
    assert a == pytest.approx(5.0)
    sol = solve_ivp(lambda t, e: -a * e, (0.0, t_left), [1.0], rtol=1e-10, atol=1e-12)
    assert sol.y[0, -1] == pytest.approx(math.exp(-1.0), rel=1e-6)
    for bad in ((0.0, 0.2, 1.0, amax), (omega, 0.2, 0.0, amax), (omega, 0.2, 1.0, 1.0)):
        with pytest.raises(ValueError):
            handover_pole(*bad)


def test_the_momentum_dcm_offset_turns_the_rate_into_a_cmp_offset_of_l():
    """Integrated numerically, ``x'' = omega² (x - p) + momentum_accel(dL/dt)`` with a
    swinging ``L(t)`` (both axes): ``xi + momentum_dcm_offset(L)`` obeys ``omega ((it) - p)
    - (L_y, -L_x) / (m z)``, the offset of ``L``, not of its rate."""
    mass, z = 85.0, 0.871
    p = np.array([0.02, -0.01])

    def ang(t):  # [N·m·s], and its rate
        return (np.array([3.0 * math.sin(9.0 * t), -7.0 * math.cos(6.0 * t)]),
                np.array([27.0 * math.cos(9.0 * t), 42.0 * math.sin(6.0 * t)]))

    def rhs(t, s):
        return [*s[2:], *(OMEGA**2 * (s[:2] - p) + momentum_accel(ang(t)[1], mass, z))]

    ts = np.linspace(0.0, 1.0, 2001)
    sol = solve_ivp(rhs, (0.0, 1.0), [0.0, 0.0, 0.1, 0.0], t_eval=ts, rtol=1e-11, atol=1e-12)
    xi = sol.y[:2].T + sol.y[2:].T / OMEGA
    shifted = xi + np.array([momentum_dcm_offset(ang(t)[0], mass, z, OMEGA) for t in ts])
    rate = np.gradient(shifted, ts, axis=0, edge_order=2)
    cmp_offset = np.array([[ang(t)[0][1], -ang(t)[0][0]] for t in ts]) / (mass * z)
    want = OMEGA * (shifted - p) - cmp_offset
    np.testing.assert_allclose(rate[5:-5], want[5:-5], atol=2e-5)
    # the plain DCM sees the rate instead: larger by the swing's frequency over omega
    plain = np.gradient(xi, ts, axis=0, edge_order=2) - OMEGA * (xi - p)
    assert np.max(np.abs(plain)) > 1.5 * np.max(np.abs(cmp_offset))


def test_angular_momentum_taken_out_by_the_ground_becomes_the_stated_com_velocity():
    """``momentum_velocity(L0)`` is the CoM velocity ``momentum_accel`` adds while the ground
    takes ``L`` from ``L0`` to zero, whatever the profile; on the LIP, taken out at once it
    moves the DCM by that over omega, and slower (held, as the hip strategy's trunk does)
    by less."""
    mass, z = 85.0, 0.871
    l0 = np.array([-2.0, 9.0])  # a push forward and to the left on the torso
    assert momentum_velocity(l0, mass, z)[0] > 0.0 and momentum_velocity(l0, mass, z)[1] > 0.0

    def shift(tau: float, lip: bool) -> np.ndarray:  # L = l0 exp(-t / tau); DCM change
        def rhs(t, s):
            rate = -l0 / tau * math.exp(-t / tau)
            pull = OMEGA**2 * s[:2] if lip else 0.0 * s[:2]  # ZMP held at the start
            return [*s[2:], *(pull + momentum_accel(rate, mass, z))]
        end = 30.0 * tau if not lip else 3.0
        sol = solve_ivp(rhs, (0.0, end), [0.0] * 4, rtol=1e-11, atol=1e-13, max_step=tau / 4)
        x, v = sol.y[:2, -1], sol.y[2:, -1]
        return v if not lip else (x + v / OMEGA) * math.exp(-OMEGA * end)

    want = momentum_velocity(l0, mass, z)
    for tau in (0.005, 0.05, 0.3):
        np.testing.assert_allclose(shift(tau, lip=False), want, rtol=1e-6)
    np.testing.assert_allclose(shift(0.002, lip=True), want / OMEGA, rtol=0.01)
    slow = shift(0.3, lip=True)  # held 0.3 s: the DCM moves 1 / (1 + omega tau) as far
    np.testing.assert_allclose(slow, want / OMEGA / (1.0 + OMEGA * 0.3), rtol=1e-4)
