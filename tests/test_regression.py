"""No change moves behaviour unnoticed: a lockstep run gives the reference summary.json
(tests/data/regression.<model>.summary.json), wall-clock fields aside.

The references were written before the namespace move (which changed nothing), and
rewritten when the planner's default QP solver became DAQP (exact active set: the
LIP's 20 N*s push no longer moves its footstep by 0.2 mm of OSQP tolerance; the robot's
footstep changes moved by at most 4 mm), and again when summary.json gained
``fall_analysis`` (nothing else moved), and for the robot when the swing foot was
levelled against the measured lean (its second push still makes it fall, at 5.27 s instead
of 5.33 s), and for the robot when its stabilizer's second pole became scheduled by the time
to the next touch-down (omega, up to 8 /s near it; fixed 8 /s before): the second push, 20 N*s
diagonally forward, still makes it fall, at 5.33 s instead of 5.27 s; and for the robot
when the desired model and the plan took in the whole body's angular momentum: the second
push is now survived (a footstep response) and the first is absorbed by the soles ("none",
a footstep before); and for the robot when the stabilizer's sole margin went from 1 cm
to 5 mm: the second push is now met with the ZMP alone ("zmp", a footstep before), still
survived; and for the robot when the double support's load split and CoPs came to realize
the modified ZMP exactly and a landed foot with no load began to seek the ground: both
pushes are met as before (the second "zmp", survived), with a smaller virtual ZMP for the
second (30.3 -> 20.2 mm); and for the robot when its soles' contacts gained torsional
friction, elliptic cones and stiffer friction (model 0.3.0): both pushes are met as before,
the second's virtual ZMP 20.2 -> 22.6 mm; and for both when summary.json's planner gained
``full_sole`` (the robot's strict plans on the full soles; 0 in both runs, nothing else
moved); and for the robot when its F/T wrenches went to the world through its own
kinematics instead of the simulator's ankle poses, its desired model started from its
own model's CoM, and summary.json gained ``robot`` (issue #14): the second push's
virtual ZMP 22.59 -> 22.71 mm, its ZMP shift 14.18 -> 14.23 mm, nothing else by more than
0.05 mm; and for the robot when its estimator began to learn the IMU's tilt error from
the flat loaded soles (what it learns here is the soles' own sub-milliradian tilt on
the soft contact): the second push's virtual ZMP 22.71 -> 19.91 mm, its ZMP shift
14.23 -> 12.72 mm, the largest landing error 5.2 -> 5.0 mm; and for the robot when its
stabilizer began to take the push's measured angular momentum as the CoM velocity it will
become (``WholeBodyParams.push_momentum``): both pushes are met as before (the second
"zmp", survived), the second's virtual ZMP 19.91 -> 29.59 mm (it sees the push's
rotation at once), its ZMP shift 12.72 -> 12.60 mm, the largest landing error 5.0 ->
4.5 mm; and for the robot when its IK began to keep the reference's yaw momentum small
(``WholeBodyParams.yaw_momentum``): nothing moved by more than 0.2 mm (the second push's
virtual ZMP 29.59 -> 29.66 mm, the largest landing error 4.5 -> 4.7 mm); and for both when
summary.json's planner gained ``capped`` and ``capped_solves`` (re-plans and QP solves
stopped at the iteration limit; 0 in both runs, nothing else moved, the relaxed QP's new
form included: neither run relaxes a plan); and for the robot when its foot force
difference control's damping went from 1e4 to 5e3 N*s/m: both pushes met as before, the
second's virtual ZMP 29.66 -> 29.55 mm, its ZMP shift 12.67 -> 12.59 mm, the largest
landing error 4.8 -> 4.7 mm, the QP iteration p99 19.35 -> 19.45. If a later change is
meant to change behaviour, rewrite them from a run of tests/data/regression.toml and say in
the commit what moved and why.

The references hold with and without AVX-512: on machines with it numpy's own SIMD loops
for ``power``, ``exp`` and ``arctan2`` differ from the C library's in the last bit, and the
planner's powers went through them (the robot's QP iteration p99 read 19.45 instead of
19.35); they now go through libm on every machine (``pushsim.planner.libm``), which the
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
