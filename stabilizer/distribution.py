"""Distribution of the modified ZMP into per-foot CoP targets (what the ankle damping tracks).

* Single support: the stance foot takes the whole modified ZMP; the swing foot has
  no target (its ankle damping relaxes it to flat).
* Double support: the load split between the feet is the force difference control's
  (:mod:`pushsim.stabilizer.force_difference`); within each foot, the CoP target is
  its ankle point shifted by the stabilizer's offset ``p_mod - p_ref``, clipped to
  that foot's sole. The plan's own ZMP moves between the feet in double support, so
  only the stabilizer's correction is asked of each foot's CoP.
"""

from __future__ import annotations

import numpy as np

from pushsim.planner.gait import LEFT, RIGHT, Phase
from pushsim.planner.support import Foot, Sole, polygon, project


def desired_cops(phase: Phase, feet: dict[int, Foot], p_mod: np.ndarray, p_ref: np.ndarray,
                 sole: Sole) -> dict[int, np.ndarray | None]:
    """Per-foot CoP targets realizing the modified ZMP (module docstring).

    Args:
        phase: The gait phase now (its ``kind`` "ss" or "ds", and the stance foot).
        feet: Footholds keyed ``LEFT`` and ``RIGHT``.
        p_mod: The modified ZMP [m], (2,).
        p_ref: The plan's ZMP reference [m], (2,).
        sole: Sole each target is clipped to (with its margin).

    Returns:
        Target CoP [m] per side, None for a foot with no target.
    """
    if phase.kind == "ss":
        return {phase.stance: p_mod, -phase.stance: None}
    offset = p_mod - p_ref
    return {side: project(feet[side].xy + offset, polygon((feet[side],), sole))
            for side in (LEFT, RIGHT)}
