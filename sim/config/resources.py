"""Where pushsim's data lives: the robot model and the built-in scenarios.

The repository's root is the package ``pushsim`` (pyproject.toml maps it so), and
``models/e2dr/`` and ``scenarios/`` ship in the wheel as package data. So the same
paths, relative to this file, hold in a checkout (editable install) and in an
installed wheel: nothing is copied, and nothing depends on the working directory.
"""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[2]  # the checkout, or site-packages/pushsim
MODEL_DIR = Path(os.environ.get("PUSHSIM_MODEL_DIR", PACKAGE_ROOT / "models" / "e2dr"))
SCENARIO_DIR = PACKAGE_ROOT / "scenarios"
DEFAULT_SCENARIO = "paper_fig7"  # what `pushsim run` runs with no argument


def builtin_scenarios() -> dict[str, Path]:
    """The built-in scenarios: file stem (its ``name``, a test checks) -> path, sorted."""
    return {p.stem: p for p in sorted(SCENARIO_DIR.glob("*.toml"))}
