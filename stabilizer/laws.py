"""Inclination-error controller (36) and model-ZMP (virtual ZMP) controller (37), (38).

Paper section V. The upper-body inclination estimated by the IMU is treated as
a horizontal CoM displacement of the inverted pendulum (its Fig. 4), so the
state error is ``Delta x = x_des - x_act`` of the two LIPs of its Fig. 5.

Gains by pole placement. With ``e = x_act - x_des`` and the actual ZMP moved by
``Delta p`` the error obeys ``e'' = omega² (e - Delta p)``. The law (36),
``Delta p_stab = -k_x Delta x - k_v Delta x'``, closes it to
``s² + omega² k_v s + omega² (k_x - 1) = 0``. Poles at ``-omega`` (the paper's
choice, after Sugihara: the CoM error then follows its DCM error with the
pendulum's own time constant) and ``-alpha`` give

    k_x = 1 + alpha / omega,   k_v = (omega + alpha) / omega².

Equivalently ``Delta p_stab = (1 + alpha/omega) * (DCM error)``: alpha is the
rate at which the DCM error decays. Default ``alpha = omega``: a critically
damped double pole — the error DCM halves in ln 2 / omega = 0.2 s, fast enough
to settle within one step (0.75 s), while a faster pole would demand more ZMP
than the sole offers for every push and hand more of each push to the virtual
ZMP (saturation) and, on the robot, amplify IMU noise.

Saturation and the virtual ZMP (37). The modified ZMP ``p_ref + Delta p_stab``
is projected onto the support polygon (shrunk by a margin); what the feet
cannot realize, ``Delta p_virt = -(Delta p_stab - Delta p_lim)``, is applied to
the desired model instead, moving the desired CoM toward the actual one. With
it the error dynamics stay exactly linear (the saturated part is made up by
the desired model), so the error DCM decays at alpha whatever saturates —
which is the prediction the planner uses for (38): ``virt(s) = virt(0) e^(-alpha s)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from pushsim.planner.support import project


class Gains(NamedTuple):
    """Gains of (36): k_x [-], k_v [s], and the second pole alpha [1/s]."""

    k_x: float
    k_v: float
    alpha: float

    @classmethod
    def from_poles(cls, omega: float, alpha: float | None = None) -> Gains:
        """Poles at -omega and -alpha (default alpha = omega)."""
        a = omega if alpha is None else alpha
        if not a > 0:
            raise ValueError(f"the second pole must be stable, alpha > 0 (got {a})")
        return cls(1.0 + a / omega, (omega + a) / omega**2, a)


def handover_pole(omega: float, time_left: float, handover: float, alpha_max: float) -> float:
    """The second pole [1/s] that hands an error to the planner before the foot lands.

    The virtual ZMP (37) carries the part of a DCM error the soles cannot take to the
    desired model, and from there to the planner, at the rate ``alpha``: after a time
    ``T`` a share ``e^(-alpha T)`` of it is still unseen. With ``time_left`` until the
    next touch-down whose landing the planner can still move, ``alpha = handover /
    time_left`` leaves ``e^(-handover)`` of it unseen then; it is kept within
    ``[omega, alpha_max]`` (a slow pole uses the soles longer, a fast one asks more ZMP
    of them on every push). Not a standing gait: ``time_left`` inf gives omega.
    """
    if not (omega > 0 and handover > 0 and alpha_max >= omega):
        raise ValueError("need omega > 0, handover > 0 and alpha_max >= omega "
                         f"(got {omega}, {handover}, {alpha_max})")
    return min(max(handover / max(time_left, 1e-9), omega), alpha_max)


class Output(NamedTuple):
    """One stabilizer tick (world frame, [m])."""

    stab: np.ndarray  # Delta p_stab (36)
    lim: np.ndarray  # Delta p_lim: the part the support polygon allows
    virt: np.ndarray  # Delta p_virt (37)
    modified: np.ndarray  # p_ref + Delta p_lim: the ZMP the feet must realize


def stabilize(gains: Gains, dx: npt.ArrayLike, dv: npt.ArrayLike, p_ref: npt.ArrayLike,
              polygon: np.ndarray) -> Output:
    """(36) then saturation then (37).

    Args:
        gains: Gains of (36).
        dx: Delta x = x_des - x_act [m], (2,).
        dv: Its rate [m/s], (2,).
        p_ref: ZMP reference of the plan [m], (2,).
        polygon: Support polygon the modified ZMP must stay in (CCW vertices).
    """
    stab = -gains.k_x * np.asarray(dx, float) - gains.k_v * np.asarray(dv, float)
    p_ref = np.asarray(p_ref, float)
    modified = project(p_ref + stab, polygon)
    lim = modified - p_ref
    return Output(stab, lim, -(stab - lim), modified)


def momentum_accel(rate: npt.ArrayLike, mass: float, height: float) -> np.ndarray:
    """The horizontal CoM acceleration [m/s²] a centroidal angular momentum rate adds to the LIP.

    About the CoM ``c`` at height ``z``, with the ground's force ``f`` at the ZMP ``p``,
    ``dL/dt = (p - c) x f``; its x and y rows with ``f_z = m g`` give
    ``c'' = omega² (c - p) + (-dL_y/dt, dL_x/dt) / (m z)``. A body swinging forward
    below the CoM (a swing leg) makes ``dL_y/dt < 0`` and so speeds the CoM up, at the
    same ZMP (the centroidal moment pivot is behind the ZMP).

    Args:
        rate: dL/dt about the CoM, x and y [N·m], (2,).
        mass: Total mass [kg].
        height: CoM height above the ground [m].
    """
    r = np.asarray(rate, float)
    return np.array([-r[1], r[0]]) / (mass * height)


def momentum_dcm_offset(ang: npt.ArrayLike, mass: float, height: float,
                        omega: float) -> np.ndarray:
    """What a centroidal angular momentum adds to the DCM the planner is given [m].

    With :func:`momentum_accel`, the DCM obeys ``xi' = omega (xi - p) - omega (dL_y/dt,
    -dL_x/dt) / (m g)``. The shifted point ``xi_s = xi + (L_y, -L_x) / (m z omega)``
    then obeys ``xi_s' = omega (xi_s - p) - (L_y, -L_x) / (m z)``: a CMP offset
    ``(L_y, -L_x) / (m z omega)`` proportional to ``L`` instead of its rate, which over
    a gait's step averages near zero (walking at
    0.3 m/s, ``L_y`` swings between -7 and +4 N·m·s: -28 to +15 mm). This offset is
    added to the DCM of the planner's request, so that it plans the step as the whole
    body will take it (the swing leg's momentum given back by the landing).

    Args:
        ang: Angular momentum about the CoM, x and y [N·m·s], (2,).
        mass: Total mass [kg].
        height: CoM height [m].
        omega: LIP natural frequency [1/s].
    """
    a = np.asarray(ang, float)
    return np.array([a[1], -a[0]]) / (mass * height * omega)


def momentum_velocity(ang: npt.ArrayLike, mass: float, height: float) -> np.ndarray:
    """The CoM velocity [m/s] an angular momentum about the CoM becomes, taken out by the ground.

    From :func:`momentum_accel`, the ground taking ``L`` out (to zero) adds
    ``(L_y, -L_x) / (m z)`` to the CoM's velocity, whatever the ZMP does meanwhile; at
    once, it adds exactly that, and the DCM moves by it over omega. A push ``J`` at a
    height ``h`` above the CoM gives ``L = h J`` besides ``J`` of linear momentum, so
    the CoM ends up with ``(1 + h / z) J / m``: the 1.34 times of a torso push (the lab
    notebook, "Where the robot/LIP gap is").

    Args:
        ang: Angular momentum about the CoM, x and y [N·m·s], (2,).
        mass: Total mass [kg].
        height: CoM height [m].
    """
    a = np.asarray(ang, float)
    return np.array([a[1], -a[0]]) / (mass * height)


class LipState(NamedTuple):
    """CoM position and velocity of a LIP [m, m/s], (2,) each."""

    x: np.ndarray
    v: np.ndarray

    def dcm(self, omega: float) -> np.ndarray:
        """The DCM xi = x + v / omega [m]."""
        return self.x + self.v / omega


def lip_step(state: LipState, zmp: Sequence[float] | np.ndarray, dt: float, omega: float,
             accel: Sequence[float] | np.ndarray = (0.0, 0.0)) -> LipState:
    """Exact LIP step ``x'' = omega² (x - p) + a`` with p and a held over dt (zero-order hold)."""
    c, s = math.cosh(omega * dt), math.sinh(omega * dt)
    w2 = omega**2
    x, v = np.asarray(state.x, float).tolist(), np.asarray(state.v, float).tolist()
    new_x, new_v = [], []
    for i in range(2):  # per axis in floats: numpy's array operations, in order, to the bit
        p = float(zmp[i]) - float(accel[i]) / w2
        e = x[i] - p
        new_x.append(p + c * e + s * v[i] / omega)
        new_v.append(omega * s * e + c * v[i])
    return LipState(np.array(new_x), np.array(new_v))
