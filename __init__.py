"""pushsim: humanoid push recovery in MuJoCo after Kamioka et al. (ICRA 2018).

The Python API (the CLI is :mod:`pushsim.sim.cli`)::

    import pushsim

    result = pushsim.run("paper_fig7", log=False)      # a built-in name, a path or a Scenario
    result.fell, result.summary["pushes"][0]["response"], result.trace.p_ref, result.out

    sc = pushsim.load_scenario("walk_in_place").with_push(t=12.0, impulse=20.0)
    pushsim.run(sc, model="lip")

Subpackages: :mod:`pushsim.planner` (the DCM and the ZMP/footstep QP),
:mod:`pushsim.stabilizer` (every law from plan and measured state to foot poses),
:mod:`pushsim.sim` (the two plants, the whole-body controller, the planner process,
outputs and experiments). Importing ``pushsim`` is cheap: MuJoCo and the rest load
when a run needs them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"
__all__ = ["Push", "Result", "Scenario", "ScenarioError", "builtin_scenarios", "load_scenario",
           "run"]

_LAZY = {
    "run": "pushsim.sim.api", "Result": "pushsim.sim.api",
    "load_scenario": "pushsim.sim.api", "builtin_scenarios": "pushsim.sim.api",
    "Scenario": "pushsim.sim.config.scenario", "Push": "pushsim.sim.config.scenario",
    "ScenarioError": "pushsim.sim.config.scenario",
}

if TYPE_CHECKING:
    from pushsim.sim.api import Result, builtin_scenarios, load_scenario, run
    from pushsim.sim.config.scenario import Push, Scenario, ScenarioError


def __getattr__(name: str) -> Any:
    """The API's names, imported on first use (PEP 562)."""
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'pushsim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
