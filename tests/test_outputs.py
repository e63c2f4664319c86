"""The run's records and figures stay small on long runs, and keep what they show."""

import numpy as np

from pushsim.planner.planner import Footstep, Plan
from pushsim.planner.support import Foot
from pushsim.sim.outputs.figures import envelope
from pushsim.sim.walker import PlanRecord


def test_envelope_keeps_every_buckets_extremes_in_time_order():
    rng = np.random.default_rng(3)
    n, buckets = 100_003, 500
    t = np.arange(n) * 0.002
    y = np.cumsum(rng.normal(size=n))
    y[54_321] += 1e3  # a one-sample spike
    y[70_000:70_400] = np.nan  # both feet in the air: a whole bucket without a value
    t2, y2 = envelope(t, y, buckets)
    assert len(t2) <= 2 * buckets and np.all(np.diff(t2) > 0)
    assert np.nanmax(y2) == np.nanmax(y) and np.nanmin(y2) == np.nanmin(y)
    size = -(-n // buckets)
    for b in range(-(-n // size)):  # each bucket's least and greatest finite sample is drawn
        seg = y[b * size:(b + 1) * size]
        drawn = y2[(t2 >= t[b * size]) & (t2 <= t[min((b + 1) * size, n) - 1])]
        if np.any(np.isfinite(seg)):
            assert np.nanmin(seg) in drawn and np.nanmax(seg) in drawn
        else:
            assert np.all(np.isnan(drawn)) and len(drawn) >= 1  # the line breaks
    short = np.arange(10.0)
    assert envelope(short, short, buckets)[1] is short


def _plan(t0: float, x: float, delta=(0.0, 0.0)) -> Plan:
    steps = (Footstep(3, 1, Foot(x, 0.09), 0.4), Footstep(4, -1, Foot(x, -0.09), 1.0))
    return Plan(t0, np.ones(2), np.zeros((2, 2, 10)), steps, np.array(delta), 3, "solved",
                "solved", 0.4, 25, 0.9)


def test_plan_records_share_equal_parts_and_keep_what_outputs_read():
    a = PlanRecord.of(_plan(0.0, 0.1))
    b = PlanRecord.of(_plan(0.01, 0.1), a)
    c = PlanRecord.of(_plan(0.02, 0.2, (0.1, 0.0)), b)
    assert b.footsteps is a.footsteps and b.delta is a.delta  # equal: shared
    assert c.footsteps is not b.footsteps and c.delta is not b.delta
    assert c.landing(4) == Foot(0.2, -0.09) and c.landing(9) is None
    assert list(c.delta) == [0.1, 0.0] and not c.delta.flags.writeable
    assert (c.t0, c.changed_step, c.status, c.polished, c.timing, c.crossover) == \
        (0.02, 3, "solved", True, None, 0)
    assert not hasattr(c, "w")  # the ZMP pieces are not kept


def test_the_fast_vector_norm_and_levelling_axis_are_numpys_to_the_bit():
    """The per-tick shortcuts give numpy's own bits: the norm (sim.conventions.norm) and
    the levelling's tilt axis and its length (stabilizer.level.lean)."""
    import math

    from pushsim.sim.conventions import norm

    rng = np.random.default_rng(7)
    for scale in (1e-9, 1e-3, 1.0, 1e3):
        for v in rng.normal(size=(2000, 4)) * scale:
            assert norm(v) == np.linalg.norm(v) and norm(v[:3]) == np.linalg.norm(v[:3])
            up = v[:3]
            axis = np.cross([0.0, 0.0, 1.0], up)
            assert np.array_equal(np.array([-up[1], up[0], 0.0]), axis)
            assert math.sqrt(up[0] * up[0] + up[1] * up[1]) == np.linalg.norm(axis)
