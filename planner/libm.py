"""Element-wise powers, exponentials and angles by the C library, on any machine.

numpy's own loops for ``power``, ``exp``, ``log`` and ``arctan2`` on float64 arrays are the
C library's (libm's) functions, element by element, on most x86 machines, but on machines
with AVX-512 numpy dispatches SIMD loops of its own, whose results differ from libm's in the
last bit (in 5 % of the elements, measured on numpy 2.4). Through the planner's constraints
such a bit changes a re-plan's QP iterations, so a lockstep run would not give the same
bits on both kinds of machine. These functions call libm for each element, as Python's
``**`` and :mod:`math` do, whatever numpy dispatches: the bits numpy gives on a machine
without AVX-512. For the small arrays of the planner's rows and the swing's samples.
"""

from __future__ import annotations

import math
import operator

import numpy as np
import numpy.typing as npt

_POW = np.frompyfunc(operator.pow, 2, 1)
_EXP = np.frompyfunc(math.exp, 1, 1)
_ATAN2 = np.frompyfunc(math.atan2, 2, 1)


def _floats(x: npt.ArrayLike) -> np.ndarray:
    return np.asarray(x, dtype=float).astype(object)  # elements as Python floats


def power(base: npt.ArrayLike, exponent: npt.ArrayLike) -> np.ndarray:
    """``base ** exponent`` element-wise (broadcast), each by libm's ``pow``."""
    return np.asarray(_POW(_floats(base), _floats(exponent)), dtype=float)


def exp(x: npt.ArrayLike) -> np.ndarray:
    """``e ** x`` element-wise, each by libm's ``exp``."""
    return np.asarray(_EXP(_floats(x)), dtype=float)


def arctan2(y: npt.ArrayLike, x: npt.ArrayLike) -> np.ndarray:
    """The angle of (x, y) element-wise (broadcast), each by libm's ``atan2``."""
    return np.asarray(_ATAN2(_floats(y), _floats(x)), dtype=float)
