"""Physical push limits of the LIP for a forward push at the start of single support.

The yardstick for capability figures (DESIGN.md's table is these formulas at
h = 0.85 m). A forward impulse J moves the DCM by ``J / (m omega)``; walking in
place its nominal x is at the stance ankle when single support starts. With the
ZMP held at the toe (``front`` ahead of the ankle) the DCM's lead over the toe,
d, grows as ``d e^(omega t)``:

* no step (ankle/ZMP only): captured iff ``d <= 0``:  ``J = m omega front``;
* one step of length L at the end of single support (t_ss), the ZMP then at the
  new toe: ``d e^(omega t_ss) <= L``;
* a step of L every step time T from then on (fixed timing):
  ``d e^(omega t_ss) <= L (1 + e^(-omega T) + e^(-2 omega T) + ...) = L / (1 - e^(-omega T))``.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class Limits(NamedTuple):
    """Largest survivable impulses [N·s] by strategy."""

    no_step: float
    one_step: float
    steps: float

    def delta_v(self, mass: float) -> tuple[float, float, float]:
        """The same as CoM velocity changes [m/s]."""
        return self.no_step / mass, self.one_step / mass, self.steps / mass


def forward_push_limits(mass: float, omega: float, front: float, step: float,
                        single_support: float, step_time: float) -> Limits:
    """The three limits of the module docstring.

    Args:
        mass: Robot mass [kg].
        omega: LIP natural frequency [1/s].
        front: Sole front edge ahead of the ankle [m].
        step: Largest forward step L [m].
        single_support: Single-support time t_ss [s].
        step_time: Step time T [s].
    """
    k = mass * omega
    lead = step * math.exp(-omega * single_support)
    return Limits(k * front, k * (front + lead),
                  k * (front + lead / (1.0 - math.exp(-omega * step_time))))


def half_sine_factor(duration: float, omega: float) -> float:
    """How much of a half-sine impulse of this duration reaches the DCM, relative to a kick.

    A force F(s) from the push start moves the DCM (seen from the push start) by
    ``int F(s) e^(-omega s) ds / (m omega)``; for ``F = F0 sin(pi s / D)`` that is
    ``a (1 + e^(-omega D)) / (a² + omega²)`` per unit peak with ``a = pi / D``,
    against ``2 D / pi`` for the impulse itself. Divide the limits by it to get
    the impulse of such a push that just reaches them (0.92 for 50 ms, omega 3.36).
    """
    a = math.pi / duration
    return a * (1.0 + math.exp(-omega * duration)) / (a * a + omega * omega) / (2.0 * duration
                                                                               / math.pi)
