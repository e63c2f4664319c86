"""Foot force difference control: in double support, share the load as the modified ZMP asks.

Two stiff feet on the ground make the load split statically indeterminate: the
ankle damping (:mod:`pushsim.stabilizer.ankle`) moves the CoP within each foot, not
the load between them, so without this law the measured ZMP lags the modified one
through every weight transfer. The desired split ``f_L = a f_z, f_R = (1 - a) f_z``
is the distribution's (:func:`pushsim.stabilizer.distribution.distribute`: with the
feet's CoP targets it realizes the modified ZMP), and the feet's height difference z
follows

    z' = (dF_des - dF_meas) / D - z / T,   dF = f_L - f_R,   |z| <= max_z,

the left foot's reference lowered by z/2 and the right one raised by z/2 (a
lowered foot presses harder).

* ``D`` [N·s/m]: 1000 N of load error moves the feet apart at 1000 / D m/s; the
  whole-body default 1e4 gives 0.1 m/s, so a full 833 N transfer error is
  met at 0.083 m/s, 1 mm in 12 ms, against a 0.25 s double support.
* ``T`` [s]: brings z back toward 0 in single support (0.1 s).
* ``max_z``: 2 cm, so that no load reading can move either foot more than 1 cm
  from its reference height.
"""

from __future__ import annotations

from pushsim.planner.gait import LEFT, RIGHT


class ForceDifference:
    """The law above; :attr:`z` is the height difference [m] (left lowered by z/2).

    Args:
        damping: D [N·s/m].
        recover: T [s].
        max_z: Limit of |z| [m].

    Raises:
        ValueError: A non-positive damping, recovery time or limit.
    """

    def __init__(self, damping: float, recover: float = 0.1, max_z: float = 0.02):
        for name, value in (("damping", damping), ("recover", recover), ("max_z", max_z)):
            if not value > 0:
                raise ValueError(f"{name} must be > 0 (got {value})")
        self.damping, self.recover, self.max_z = damping, recover, max_z
        self.z = 0.0

    def update(self, share: float | None, f_left: float, f_right: float,
               dt: float) -> dict[int, float]:
        """Advance by dt; each foot's height offset [m], keyed ``LEFT`` and ``RIGHT``.

        Args:
            share: The left foot's desired share ``a`` of the load in [0, 1]
                (:func:`pushsim.stabilizer.distribution.distribute`), None to relax
                (single support).
            f_left: Measured vertical load of the left foot [N].
            f_right: Same for the right foot [N].
            dt: Time step [s].
        """
        rate = -self.z / self.recover
        total = f_left + f_right
        if share is not None and total > 1.0:
            a = min(max(float(share), 0.0), 1.0)
            rate += ((2.0 * a - 1.0) * total - (f_left - f_right)) / self.damping
        self.z = min(max(float(self.z + rate * dt), -self.max_z), self.max_z)
        return {LEFT: -0.5 * self.z, RIGHT: 0.5 * self.z}
