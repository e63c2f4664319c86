"""No change moves behaviour unnoticed: a lockstep run gives the reference summary.json
(tests/data/regression.<model>.summary.json), wall-clock fields aside.

If a change is meant to change behaviour, rewrite the references from a run of
tests/data/regression.toml, and say in CHANGELOG.md ("Regression references") and in the
commit what moved and why; the history of every rewrite is there.

The references hold with and without AVX-512: on machines with it numpy's own SIMD loops
for ``power``, ``exp`` and ``arctan2`` differ from the C library's in the last bit, so the
planner's powers go through libm on every machine (``pushsim.planner.libm``), which the
last test checks where numpy has those loops to switch off.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import pushsim

DATA = Path(__file__).parent / "data"
WALL_CLOCK = {"wall_time", "realtime_factor", "machine", "control_tick_ms", "qp_solve_ms",
              "cycle_ms", "latency_ms"}


def _without_wall_clock(x):
    if isinstance(x, dict):
        return {k: _without_wall_clock(v) for k, v in x.items() if k not in WALL_CLOCK}
    if isinstance(x, list):
        return [_without_wall_clock(v) for v in x]
    return x


@pytest.mark.slow
@pytest.mark.parametrize("model", ["lip", "mujoco"])
def test_summary_is_the_reference(model, tmp_path):
    result = pushsim.run(DATA / "regression.toml", model=model, log=False, out=tmp_path)
    got = json.loads((tmp_path / "summary.json").read_text())
    want = json.loads((DATA / f"regression.{model}.summary.json").read_text())
    assert got["wall_time"] > 0.0 and got == dict(result)  # the API returns what it wrote
    assert _without_wall_clock(got) == _without_wall_clock(want)


# The run's trace, hashed: every float array of the two-LIP model's regression run
_TRACE_DIGEST = """
import hashlib, numpy as np, pushsim.sim.plants.plant as plant, pushsim.sim.config.scenario as sc
r = plant.simulate(sc.load_scenario(%r), "lip")
h = hashlib.sha256()
for name, a in sorted(r.trace._asdict().items()):
    if isinstance(a, np.ndarray) and a.dtype.kind == "f":
        h.update(name.encode() + np.ascontiguousarray(a).tobytes())
print(h.hexdigest())
"""


def _avx512_loops() -> list[str]:
    """The AVX-512 features numpy dispatches its loops to on this machine."""
    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:  # numpy 1.x
        from numpy.core import _multiarray_umath as umath  # type: ignore[no-redef]
    return [f for f in umath.__cpu_dispatch__
            if ("512" in f or f == "X86_V4") and umath.__cpu_features__.get(f)]


@pytest.mark.slow
def test_a_lockstep_run_is_the_same_bits_with_numpys_avx512_loops_switched_off():
    """The two-LIP model's regression run, trace and all, gives the same bits with numpy's
    AVX-512 loops (this machine's) as without them (NPY_DISABLE_CPU_FEATURES: the loops of
    a machine without AVX-512, where the references were written)."""
    off = _avx512_loops()
    if not off:
        pytest.skip("numpy dispatches no AVX-512 loops on this machine: nothing to switch off")
    script = _TRACE_DIGEST % str(DATA / "regression.toml")
    digests = [subprocess.run([sys.executable, "-c", script], env={**os.environ, **extra},
                              capture_output=True, text=True, check=True).stdout.strip()
               for extra in ({}, {"NPY_DISABLE_CPU_FEATURES": " ".join(off)})]
    assert len(digests[0]) == 64 and digests[0] == digests[1]
