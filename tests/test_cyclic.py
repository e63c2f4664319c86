"""xi_target closed forms against quadrature and against the bounded LIP solution."""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import quad

from pushsim.planner.cyclic import in_place_xi, segment_xi, tail_xi

OMEGA = math.sqrt(9.81 / 0.87)


def test_segment_against_quadrature():
    a, b = np.array([0.1, -0.09]), np.array([0.3, 0.09])
    T = 0.25
    ref = [OMEGA * quad(lambda s, k=k: math.exp(-OMEGA * s) * (a[k] + (b[k] - a[k]) * s / T),
                        0, T, epsrel=1e-13)[0] for k in range(2)]
    np.testing.assert_allclose(segment_xi(T, a, b, OMEGA), ref, rtol=1e-10)


def test_in_place_closed_form_equals_long_sum():
    left, right = np.array([0.0, 0.09]), np.array([0.0, -0.09])
    segs = []
    for k in range(60):
        f, s = (left, right) if k % 2 == 0 else (right, left)
        segs += [(0.25, s, f), (0.5, f, f)]
    np.testing.assert_allclose(in_place_xi(left, right, 0.5, 0.25, OMEGA),
                               tail_xi(segs, OMEGA), rtol=1e-12, atol=1e-15)


def test_target_keeps_lip_bounded():
    """Starting at xi_target the DCM stays bounded under the tail; 1 mm off, it diverges.

    Propagation is exact per segment, xi(T) = e^{wT} (xi(0) - segment_xi), with
    segment_xi checked against quadrature above.
    """
    left, right = np.array([0.0, 0.09]), np.array([0.0, -0.09])
    xi_t = in_place_xi(left, right, 0.5, 0.25, OMEGA)

    def simulate(xi, steps=12):
        peak = 0.0
        for k in range(steps):
            f, s = (left, right) if k % 2 == 0 else (right, left)
            for T, a, b in ((0.25, s, f), (0.5, f, f)):
                xi = math.exp(OMEGA * T) * (xi - segment_xi(T, a, b, OMEGA))
                peak = max(peak, float(np.max(np.abs(xi))))
        return peak

    assert simulate(xi_t) < 0.2
    assert simulate(xi_t + np.array([0.0, 1e-3])) > 1.0
