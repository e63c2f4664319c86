"""xi_target: the DCM at the horizon end that keeps the motion bounded under the ZMP after it.

For the tail ZMP p(s), s >= 0 from the horizon end, the bounded solution of
xi' = omega (xi - p) has (the architecture page, "Numerical rules"; the paper defers
to its ref. [15])

    xi_target = omega * integral_0^inf exp(-omega s) p(s) ds.

The nominal tail (the paper's Fig. 2, eq. 30) holds the ZMP at the stance foot in
single support and moves it linearly in double support, so each segment has the
closed form of (9) for degrees 0 and 1 (:func:`segment_xi`). :func:`tail_xi` sums
the segments; :func:`in_place_xi` is the closed form for walking in place, where
the tail is periodic with period 2 steps and the sum is a geometric series with
ratio exp(-2 omega T_step).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import numpy.typing as npt

from pushsim.planner.dcm import xi_mon_relative


def segment_xi(duration: float, start: npt.ArrayLike, end: npt.ArrayLike,
               omega: float) -> np.ndarray:
    """``omega * int_0^T exp(-omega s) p(s) ds`` for p linear from ``start`` to ``end``."""
    r0, r1 = xi_mon_relative(1, duration, omega)
    a, b = np.asarray(start, float), np.asarray(end, float)
    return -(a * r0 + (b - a) * r1)


def tail_xi(segments: Iterable[tuple[float, npt.ArrayLike, npt.ArrayLike]],
            omega: float) -> np.ndarray:
    """xi_target of a finite list of linear segments (duration, start, end) [m].

    After the last segment the ZMP is taken to stay at its end point.
    """
    total = np.zeros(2)
    t = 0.0
    last = np.zeros(2)
    for duration, start, end in segments:
        total = total + math.exp(-omega * t) * segment_xi(duration, start, end, omega)
        t += duration
        last = np.asarray(end, float)
    return total + math.exp(-omega * t) * last


def in_place_xi(first: npt.ArrayLike, second: npt.ArrayLike, t_ss: float, t_ds: float,
                omega: float) -> np.ndarray:
    """Closed-form xi_target for walking in place, the tail starting with a DS toward ``first``.

    The tail alternates DS(second -> first), SS(first), DS(first -> second),
    SS(second), ... forever: one period of two steps contributes
    ``P = seg(DS s->f) + e1 seg(SS f) + e2 (seg(DS f->s) + e1 seg(SS s))`` with
    ``e1 = exp(-omega t_ss)``, ``e2 = exp(-omega (t_ds + t_ss))``, and the series
    sums to ``P / (1 - exp(-2 omega (t_ds + t_ss)))``.
    """
    f, s = np.asarray(first, float), np.asarray(second, float)
    e_ds, e_step = math.exp(-omega * t_ds), math.exp(-omega * (t_ds + t_ss))
    half = lambda a, b: segment_xi(t_ds, a, b, omega) + e_ds * segment_xi(t_ss, b, b, omega)  # noqa: E731
    period = half(s, f) + e_step * half(f, s)
    return period / (1.0 - e_step**2)
