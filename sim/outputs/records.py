"""trace.npz: what a finished run keeps for ``pushsim report`` and ``pushsim render``.

* the per-tick arrays of :class:`pushsim.sim.plants.plant.Trace` (``TRACE_FIELDS``) and,
  for each push, its unpushed shadow's ZMP reference (``shadow<i>_t``, ``_ref``);
* whole-body runs: the measured ZMP ``p_meas``, the true CoM ``com``, and the
  configuration at 125 Hz (``qpos_t``, ``qpos``: MuJoCo's qpos, float32), enough to
  draw the robot again;
* the footsteps of every accepted plan (``plan_t``; ``plan_steps`` and
  ``plan_nominal``: (plans, K, 3) of x, y, yaw [m, rad], after and before the
  plan's footstep change, NaN-padded to the longest horizon).
"""

from __future__ import annotations

import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from pushsim.planner.support import Foot
from pushsim.sim.plants.spool import release

TRACE_FIELDS = ("t", "force", "p_ref", "p_mod", "virt", "dx", "xi_act", "xi_des", "feet", "delta")


def plan_footsteps(plan) -> tuple[list[Foot], list[Foot]]:
    """A plan's footsteps after and before its footstep change (nominal: the gait's)."""
    moved, nominal = [], []
    for fs in plan.footsteps:
        moved.append(fs.foot)
        changed = plan.changed_step is not None and fs.step >= plan.changed_step
        d = plan.delta
        if changed and fs.step > plan.changed_step and plan.delta2.any():
            d = d + plan.delta2  # the next landing's own change, on top
        nominal.append(Foot(fs.foot.x - d[0], fs.foot.y - d[1], fs.foot.yaw)
                       if changed else fs.foot)
    return moved, nominal


CHUNK = 10000  # rows written at a time (trace.npz's memory on a long run)

# an array to write: (shape, dtype, its rows a chunk at a time)
Rows = tuple[tuple[int, ...], np.dtype, Callable[[], Iterator[np.ndarray]]]


def _rows(a: np.ndarray, dtype=None) -> Rows:
    """``a`` (as ``dtype``) in chunks of rows, each chunk's pages handed back after it."""
    def chunks() -> Iterator[np.ndarray]:
        for c in range(0, len(a), CHUNK):
            yield np.asarray(a[c:c + CHUNK], dtype)
            release(a)

    return a.shape, np.dtype(dtype or a.dtype), chunks


def _plan_rows(plans: list) -> dict[str, Rows]:
    """plan_t, plan_steps and plan_nominal, built a chunk of plans at a time."""
    k = max((len(p.footsteps) for _, p in plans), default=0)

    def chunks(which: int) -> Callable[[], Iterator[np.ndarray]]:
        def gen() -> Iterator[np.ndarray]:
            for c in range(0, len(plans), CHUNK):
                part = plans[c:c + CHUNK]
                out = np.full((len(part), k, 3), np.nan)
                for i, (_, plan) in enumerate(part):
                    for j, foot in enumerate(plan_footsteps(plan)[which]):
                        out[i, j] = foot.x, foot.y, foot.yaw
                yield out
        return gen

    shape, f8 = (len(plans), k, 3), np.dtype(float)
    return {"plan_t": _rows(np.array([t for t, _ in plans], float)),
            "plan_steps": (shape, f8, chunks(0)), "plan_nominal": (shape, f8, chunks(1))}


def _savez(path: Path, arrays: dict[str, Rows]) -> None:
    """``np.savez_compressed``'s file, each array streamed a chunk of rows at a time."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
        for name, (shape, dtype, chunks) in arrays.items():
            with zf.open(f"{name}.npy", "w", force_zip64=True) as f:
                np.lib.format.write_array_header_1_0(f, {
                    "descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False,
                    "shape": tuple(int(d) for d in shape)})
                for chunk in chunks():
                    f.write(np.ascontiguousarray(chunk, dtype).tobytes())


def save_trace(path: Path, trace, wholebody=None) -> Path:
    """Write ``trace.npz`` (module docstring); ``wholebody``: the robot's own records."""
    arrays = {k: _rows(np.asarray(getattr(trace, k))) for k in TRACE_FIELDS}
    arrays.update(_plan_rows(trace.plans))
    if wholebody is not None:
        arrays["p_meas"] = _rows(np.asarray(wholebody.p_meas))
        arrays["com"] = _rows(np.asarray(wholebody.com))
        arrays["qpos_t"] = _rows(np.asarray(wholebody.qpos[0]), float)
        arrays["qpos"] = _rows(np.asarray(wholebody.qpos[1]), np.float32)
    for i, (s_t, s_ref, *_) in (getattr(trace, "shadows", None) or {}).items():
        arrays[f"shadow{i}_t"], arrays[f"shadow{i}_ref"] = _rows(np.asarray(s_t)), \
            _rows(np.asarray(s_ref))
    _savez(path, arrays)
    return path


class SavedTrace:
    """A trace read back from ``trace.npz`` (attribute access like the run's own)."""

    def __init__(self, path: Path):
        with np.load(path) as z:
            self.__dict__.update({k: z[k] for k in z.files})

    def __getattr__(self, name: str) -> np.ndarray:
        """Reached only for a name the file lacks (its arrays are instance attributes)."""
        raise AttributeError(f"{name}: not in this trace.npz")

    @property
    def shadows(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """Push index -> (t, ZMP reference) of its unpushed shadow run."""
        out = {}
        for key in self.__dict__:
            if key.startswith("shadow") and key.endswith("_t"):
                i = int(key[len("shadow"):-len("_t")])
                out[i] = (self.__dict__[key], self.__dict__[f"shadow{i}_ref"])
        return out

    @property
    def measured(self) -> np.ndarray | None:
        """The measured ZMP, if the run had one (whole-body runs)."""
        return self.__dict__.get("p_meas")
