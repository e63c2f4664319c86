"""``pushsim model-info``: the robot's DoF, mass, height, CoM, sensors, actuators."""

from __future__ import annotations

import argparse
import json

from rich.markup import escape
from rich.table import Table

from pushsim.sim.cli.common import (
    EXIT_OK,
    console,
)
from pushsim.sim.robot.model import model_info


def cmd_model_info(args: argparse.Namespace) -> int:
    """Print the robot's DoF, mass, height, CoM, sensors and actuators."""
    info = model_info()
    if args.json:
        print(json.dumps({
            "actuated_dof": info.n_actuated, "mass": info.mass, "height": info.height,
            "com": info.com.tolist(), "ankle_midpoint": info.ankle_midpoint.tolist(),
            "joints": info.joints, "actuators": info.actuators,
            "sensors": [{"name": n, "type": t, "dim": d} for n, t, d in info.sensors],
        }, indent=2))
        return EXIT_OK
    from pushsim.sim.robot.model import load_model

    model = load_model()
    facts = Table(title="E2-DR-class humanoid, home pose", show_header=False)
    facts.add_row("actuated DoF", f"{info.n_actuated} (+ 6 floating base)")
    facts.add_row("total mass", f"{info.mass:.2f} kg")
    facts.add_row("standing height", f"{info.height:.3f} m")
    facts.add_row("CoM (world)", "  ".join(f"{c:+.4f}" for c in info.com) + " m")
    facts.add_row("CoM ahead of ankle midpoint", f"{info.com[0] - info.ankle_midpoint[0]:+.4f} m")
    console.print(facts)
    acts = Table(title="Joints and position actuators (actuator named like its joint)",
                 caption=escape("range [rad], kp [N·m/rad], kv [N·m·s/rad], torque limit "
                                "[N·m], armature [kg·m²]"))
    for col in ("#", "joint", "range", "kp", "kv", "torque", "armature"):
        acts.add_column(col, justify="left" if col == "joint" else "right", no_wrap=True)
    for i in range(model.nu):
        j = model.actuator_trnid[i, 0]
        lo, hi = model.jnt_range[j]
        acts.add_row(str(i), model.joint(j).name, f"{lo:+.2f}..{hi:+.2f}",
                     f"{model.actuator_gainprm[i, 0]:g}", f"{-model.actuator_biasprm[i, 2]:g}",
                     f"{model.actuator_forcerange[i, 1]:g}",
                     f"{model.dof_armature[model.jnt_dofadr[j]]:g}")
    console.print(acts)
    sens = Table(title="Sensors")
    for col in ("name", "type", "dim"):
        sens.add_column(col)
    for name, kind, dim in info.sensors:
        if not name.endswith(("_pos", "_vel")):
            sens.add_row(name, kind, str(dim))
    n_enc = sum(name.endswith(("_pos", "_vel")) for name, _, _ in info.sensors)
    sens.add_row(f"<joint>_pos, <joint>_vel ({n_enc})", "jointpos, jointvel", "1 each")
    console.print(sens)
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``model-info`` subcommand's options."""
    p = sub.add_parser("model-info", help="DoF, mass, height, CoM, sensors, actuators")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_model_info)
