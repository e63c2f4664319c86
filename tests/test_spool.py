"""A long run's records on disk (pushsim.sim.plants.spool): the same values as in memory, the
pages handed back, the same run bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from pushsim.sim.config.resources import SCENARIO_DIR
from pushsim.sim.config.scenario import Push, load_scenario
from pushsim.sim.plants import spool as spool_mod
from pushsim.sim.plants.spool import Spool, release
from pushsim.sim.plants.wholebody import run_mujoco


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")



def _mapped(a: np.ndarray) -> bool:
    """Whether ``a`` is a view of a memory map (through any chain of views)."""
    while a is not None and not isinstance(a, np.memmap):
        a = a.base
    return a is not None

def test_in_memory_records_are_plain_arrays_filled_at_once():
    s = Spool()
    a, b = s.array((5, 2)), s.array((5,), 0, int)
    assert type(a) is np.ndarray and np.all(np.isnan(a))
    assert type(b) is np.ndarray and b.dtype == int and not b.any()
    s.advance(0)  # nothing to do in memory
    release(a)  # a no-op on an array that maps no file
    assert np.all(np.isnan(a)) and not s.on_disk


def test_records_on_disk_keep_every_value_across_blocks(tmp_path, monkeypatch):
    monkeypatch.setattr(spool_mod, "BLOCK", 64)
    s = Spool(tmp_path)
    a, b = s.array((1000, 2)), s.array((1000,), 0, int)
    ref_a, ref_b = np.full((1000, 2), np.nan), np.zeros(1000, int)
    rng = np.random.default_rng(0)
    for k in range(1000):
        s.advance(k)
        if k % 7:  # some ticks leave their initial value
            a[k] = ref_a[k] = rng.normal(size=2)
        b[k] = ref_b[k] = k
        if k >= 40 and k % 50 == 0:  # written late, as the swing's demands are in batches
            a[k - 40:k, 1] = ref_a[k - 40:k, 1] = rng.normal(size=40)
    assert np.array_equal(a, ref_a, equal_nan=True) and np.array_equal(b, ref_b)
    assert type(a) is np.ndarray and _mapped(a)  # a plain view of the map
    assert list(tmp_path.iterdir()) == []  # unnamed files: nothing left behind


def test_blocks_set_ahead_keep_every_value(tmp_path, monkeypatch):
    """Spool.prepare (realtime's spare time) sets pieces of the next block ahead of it; the
    records are the same as when each block is set on entering it, and in memory."""
    monkeypatch.setattr(spool_mod, "BLOCK", 64)
    monkeypatch.setattr(spool_mod, "PREPARE_ROWS", 10)
    s = Spool(tmp_path)
    arrays = [s.array((1000, 2)), s.array((1000,), 0, int), s.array((30, 3), 2.5)]
    refs = [np.full((1000, 2), np.nan), np.zeros(1000, int), np.full((30, 3), 2.5)]
    s.advance(0)
    assert not np.isnan(arrays[0][64:128]).any()  # the sparse file's zeros, not yet set
    while s.prepare(0):
        pass
    assert np.isnan(arrays[0][64:128]).all() and (arrays[2][:30] == 2.5).all()
    rng = np.random.default_rng(1)
    calls = done = 0
    for k in range(1000):
        s.advance(k)
        for _ in range(int(rng.integers(0, 4))):  # some ticks have time for more, some none
            calls += 1
            done += not s.prepare(k)
        if k % 3:
            arrays[0][k] = refs[0][k] = rng.normal(size=2)
        arrays[1][k] = refs[1][k] = -k
        if k < 30 and k % 2:
            arrays[2][k] = refs[2][k] = k
    for a, ref in zip(arrays, refs, strict=True):
        assert np.array_equal(a, ref, equal_nan=True)
    assert calls > 1000 and 0 < done < calls  # blocks were set ahead, and finished


def test_release_hands_the_pages_back_and_keeps_the_values(tmp_path):
    a = Spool(tmp_path).array((4_000_000, 2))  # 64 MB
    a[:] = 1.5
    before = _rss_mb()
    release(a[:, 1])  # any view of the map will do
    after = _rss_mb()
    assert before - after > 50.0, (before, after)
    assert float(a.sum()) == 1.2e7  # read back from the file


@pytest.fixture(scope="module")
def pushed_walk():
    sc = load_scenario(SCENARIO_DIR / "walk_forward.toml")
    return sc.model_copy(update={"duration": 2.4, "push": (
        Push(t=1.2, impulse=15.0, direction=(0.6, 0.8, 0.0)),)})


@pytest.mark.slow
def test_a_run_with_its_records_on_disk_is_the_run_in_memory_bit_for_bit(
        pushed_walk, tmp_path, monkeypatch):
    monkeypatch.setattr(spool_mod, "BLOCK", 300)  # eight blocks, the push across one
    disk = run_mujoco(pushed_walk, spool=tmp_path)
    ram = run_mujoco(pushed_walk)
    assert _mapped(disk.trace.p_ref)

    def arrays(r) -> dict[str, np.ndarray]:
        out = {f"trace.{k}": v for k, v in r.trace._asdict().items()
               if isinstance(v, np.ndarray)}
        out.update({f"wb.{k}": v for k, v in r.wholebody._asdict().items()
                    if isinstance(v, np.ndarray) and k not in ("tick_ms", "latency_ms")})
        out.update({f"health.{k}": v for k, v in r.wholebody.health._asdict().items()
                    if isinstance(v, np.ndarray)})
        out["qpos"] = r.wholebody.qpos[1]
        return out

    a, b = arrays(disk), arrays(ram)
    assert a.keys() == b.keys() and len(a) > 25
    differ = [k for k in a if not np.array_equal(a[k], b[k], equal_nan=True)]
    assert not differ
    assert disk.fell == ram.fell and disk.steps_taken == ram.steps_taken
    assert len(disk.wholebody.tick_ms) == len(disk.trace.t)


@pytest.mark.slow
def test_pushsim_run_keeps_the_records_on_disk_and_leaves_only_its_outputs(tmp_path):
    import pushsim

    sc = load_scenario(SCENARIO_DIR / "lip_walk_push.toml")
    result = pushsim.run(sc, model="lip", out=tmp_path / "run")
    assert _mapped(result.trace.p_ref)
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == [
        "figures", "scenario.json", "summary.json", "trace.npz"]
    with np.load(tmp_path / "run" / "trace.npz") as z:
        assert np.array_equal(z["p_ref"], result.trace.p_ref)
