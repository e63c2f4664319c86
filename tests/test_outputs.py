"""The run's records and figures stay small on long runs, and keep what they show."""

import numpy as np

from pushsim.planner.planner import Footstep, Plan
from pushsim.planner.support import Foot
from pushsim.sim.outputs import figures
from pushsim.sim.outputs.figures import envelope, footholds
from pushsim.sim.planning.runlog import PlanLog, Replan, ReplanLog
from pushsim.sim.robot.walker import PlanRecord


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


def test_envelope_and_footholds_read_a_chunk_at_a_time_as_at_once(monkeypatch):
    rng = np.random.default_rng(5)
    for n, buckets in ((100_003, 500), (4001, 2000), (25_000, 7)):  # 4001: buckets past the end
        t = np.arange(n) * 0.002
        y = np.cumsum(rng.normal(size=n))
        y[n // 3:n // 3 + 50] = np.nan
        whole = envelope(t, y, buckets)
        monkeypatch.setattr(figures, "ENVELOPE_SAMPLES", 997)  # many passes, odd boundaries
        parts = envelope(t, y, buckets)
        monkeypatch.undo()
        assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(whole, parts, strict=True))
    steps = np.repeat(rng.normal(size=(300, 2)), rng.integers(1, 400, size=300), axis=0)
    steps[5000:5200] = steps[0]  # a foothold seen again later
    monkeypatch.setattr(figures, "ENVELOPE_SAMPLES", 1001)
    assert np.array_equal(footholds(steps), np.unique(np.round(steps, 4), axis=0))


def test_the_run_logs_read_back_what_was_appended_to_the_bit():
    rng = np.random.default_rng(11)
    log, kept = ReplanLog(), []
    for k in range(500):
        r = Replan(float(rng.normal()), ("solved", "relaxed", "late")[k % 3],
                   float(rng.random()), float(rng.random()), int(rng.integers(0, 9000)), k % 4)
        log.append(r)
        kept.append(r)
    assert list(log) == kept and log[-1] == kept[-1] and log[3:7] == kept[3:7]
    assert len(log) == 500 and bool(log) and not ReplanLog()
    for i, name in enumerate(Replan._fields):  # the columns the summary and the log read
        assert list(log.column(name)) == [r[i] for r in kept]
    assert log.column("t").dtype == float and len(ReplanLog().column("status")) == 0
    plans, want = PlanLog(), []
    prev = None
    for k in range(40):  # the footsteps change every 10 plans, the delta every 20
        rec = PlanRecord.of(_plan(0.01 * k, 0.1 * (k // 10), (0.05 * (k // 20), 0.0)), prev)
        rec = rec._replace(status="relaxed" if k == 25 else "solved")
        plans.append((0.01 * k + 0.005, rec))
        want.append((0.01 * k + 0.005, rec))
        prev = rec
    assert len(plans) == 40 and plans.last() == want[-1][1]
    for (t, a), (u, b) in zip(plans, want, strict=True):
        assert t == u and a.t0 == b.t0 and a.footsteps is b.footsteps and a.delta is b.delta
        assert (a.status, a.changed_step, a.timing) == (b.status, b.changed_step, b.timing)
    # a record but its t0 is kept once per change: the first, new footsteps at 10, 20 (a
    # new delta with them) and 30, the relaxed plan at 25 and the solved one after it
    assert len(plans._bodies) == 6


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

    from pushsim.sim.robot.conventions import norm

    rng = np.random.default_rng(7)
    for scale in (1e-9, 1e-3, 1.0, 1e3):
        for v in rng.normal(size=(2000, 4)) * scale:
            assert norm(v) == np.linalg.norm(v) and norm(v[:3]) == np.linalg.norm(v[:3])
            up = v[:3]
            axis = np.cross([0.0, 0.0, 1.0], up)
            assert np.array_equal(np.array([-up[1], up[0], 0.0]), axis)
            assert math.sqrt(up[0] * up[0] + up[1] * up[1]) == np.linalg.norm(axis)


def test_trace_npz_streamed_in_chunks_is_what_savez_compressed_writes(tmp_path, monkeypatch):
    from pushsim.sim.outputs import records

    monkeypatch.setattr(records, "CHUNK", 7)  # many chunks, the last one short
    rng = np.random.default_rng(2)
    arrays = {"a": rng.normal(size=(101, 2, 2)), "b": np.zeros((0, 3)),
              "c": rng.normal(size=(30, 4)).astype(np.float32), "i": np.arange(50)}
    records._savez(tmp_path / "x.npz", {k: records._rows(v) for k, v in arrays.items()})
    np.savez_compressed(tmp_path / "y.npz", **arrays)
    with np.load(tmp_path / "x.npz") as x, np.load(tmp_path / "y.npz") as y:
        assert sorted(x.files) == sorted(y.files)
        for k in arrays:
            assert x[k].dtype == y[k].dtype and x[k].shape == y[k].shape
            assert np.array_equal(x[k], y[k])
    # as float32, the configurations a chunk at a time
    records._savez(tmp_path / "q.npz", {"q": records._rows(arrays["a"], np.float32)})
    with np.load(tmp_path / "q.npz") as q:
        assert np.array_equal(q["q"], arrays["a"].astype(np.float32))
