"""trace.npz: what a finished run keeps for ``pushsim report`` and ``pushsim render``.

* the per-tick arrays of :class:`pushsim.sim.plant.Trace` (``TRACE_FIELDS``) and,
  for each push, its unpushed shadow's ZMP reference (``shadow<i>_t``, ``_ref``);
* whole-body runs: the measured ZMP ``p_meas``, the true CoM ``com``, and the
  configuration at 125 Hz (``qpos_t``, ``qpos``: MuJoCo's qpos, float32), enough to
  draw the robot again;
* the footsteps of every accepted plan (``plan_t``; ``plan_steps`` and
  ``plan_nominal``: (plans, K, 3) of x, y, yaw [m, rad], after and before the
  plan's footstep change, NaN-padded to the longest horizon).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pushsim.planner.support import Foot

TRACE_FIELDS = ("t", "force", "p_ref", "p_mod", "virt", "dx", "xi_act", "xi_des", "feet", "delta")


def plan_footsteps(plan) -> tuple[list[Foot], list[Foot]]:
    """A plan's footsteps after and before its footstep change (nominal: the gait's)."""
    moved, nominal = [], []
    for fs in plan.footsteps:
        moved.append(fs.foot)
        changed = plan.changed_step is not None and fs.step >= plan.changed_step
        nominal.append(Foot(fs.foot.x - plan.delta[0], fs.foot.y - plan.delta[1], fs.foot.yaw)
                       if changed else fs.foot)
    return moved, nominal


def _plan_arrays(plans: list) -> dict[str, np.ndarray]:
    k = max((len(p.footsteps) for _, p in plans), default=0)
    steps = np.full((len(plans), k, 3), np.nan)
    nominal = np.full((len(plans), k, 3), np.nan)
    for i, (_, plan) in enumerate(plans):
        moved, base = plan_footsteps(plan)
        for j, (a, b) in enumerate(zip(moved, base, strict=True)):
            steps[i, j], nominal[i, j] = (a.x, a.y, a.yaw), (b.x, b.y, b.yaw)
    return {"plan_t": np.array([t for t, _ in plans], float), "plan_steps": steps,
            "plan_nominal": nominal}


def save_trace(path: Path, trace, wholebody=None) -> Path:
    """Write ``trace.npz`` (module docstring); ``wholebody``: the robot's own records."""
    # Any: numpy's stub reads ** of a dict as possibly its own allow_pickle flag
    arrays: dict[str, Any] = {k: np.asarray(getattr(trace, k)) for k in TRACE_FIELDS}
    arrays.update(_plan_arrays(trace.plans))
    if wholebody is not None:
        arrays["p_meas"] = np.asarray(wholebody.p_meas)
        arrays["com"] = np.asarray(wholebody.com)
        arrays["qpos_t"] = np.asarray(wholebody.qpos[0], float)
        arrays["qpos"] = np.asarray(wholebody.qpos[1], np.float32)
    for i, (s_t, s_ref, *_) in (getattr(trace, "shadows", None) or {}).items():
        arrays[f"shadow{i}_t"], arrays[f"shadow{i}_ref"] = np.asarray(s_t), np.asarray(s_ref)
    np.savez_compressed(path, **arrays)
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
