"""``pushsim params [SCENARIO]``: every controller constant, its value, unit and meaning."""

from __future__ import annotations

import argparse
import json

from rich.text import Text

from pushsim.sim.cli.common import EXIT_OK, console, load
from pushsim.sim.config.controller import HIP_PARAMS, PARAMS, as_dict, params_of


def _value(v: object, off: str | None) -> str:
    if v is None:
        return off or "-"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list | tuple):
        return ", ".join(_value(x, None) for x in v)
    return str(v).lower() if isinstance(v, bool) else str(v)


def _bound(low: float | None, high: float | None, off: str | None) -> str:
    if low is None:
        return ""
    return f"{low:g} to {high:g}" + (f', or "{off}"' if off else "")


def _indent(text: str, width: int = 76) -> str:
    """``text`` wrapped to ``width`` under a four-space indent."""
    import textwrap

    return textwrap.fill(text, width, initial_indent="    ", subsequent_indent="    ")


def cmd_params(args: argparse.Namespace) -> int:
    """List the constants in force: the defaults, or a scenario's with its [controller]."""
    scenario = load(args.scenario) if args.scenario else None
    params = params_of(None if scenario is None else scenario.controller, hip_on=True)
    values = as_dict(params)
    if args.json:
        print(json.dumps({
            "controller": {k: {"value": values[k], "unit": p.unit, "meaning": p.meaning,
                               "bound": None if p.low is None else [p.low, p.high],
                               "off": p.off, "reason": p.reason}
                           for k, p in PARAMS.items() if k != "hip"},
            "hip": {k: {"value": values["hip"][k], "unit": p.unit, "meaning": p.meaning,
                        "bound": None if p.low is None else [p.low, p.high],
                        "reason": p.reason} for k, p in HIP_PARAMS.items()},
        }, indent=2))
        return EXIT_OK
    where = f"{scenario.name}'s [controller]" if scenario else "the defaults"
    console.print(f"controller constants ({where}); set any in a scenario's [controller] "
                  "table, the hip.* ones in [controller.hip]:", soft_wrap=False)
    rows = [(name, values[name], p) for name, p in PARAMS.items() if name != "hip"]
    rows += [(f"hip.{name}", values["hip"][name], p) for name, p in HIP_PARAMS.items()]
    for name, value, p in rows:
        unit = "" if p.unit == "-" or value is None else f" {p.unit}"
        bound = _bound(p.low, p.high, p.off)
        line = Text.assemble((name, "bold"), f" = {_value(value, p.off)}{unit}")
        if bound:
            line.append(f"   ({bound})", "dim")
        console.print(line)
        console.print(_indent(p.meaning), markup=False, highlight=False)
    console.print("hip.* act when the strategy turns the hip strategy on (hip, timing, "
                  "timing+crossover). Each bound's reason: pushsim params --json, or the "
                  "docs' controller reference.", soft_wrap=False)
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``params`` subcommand's options."""
    p = sub.add_parser("params", help="every controller constant: value, unit, bound, meaning")
    p.add_argument("scenario", nargs="?", metavar="SCENARIO",
                   help="show the constants this scenario's [controller] table puts in force")
    p.add_argument("--json", action="store_true", help="machine-readable, with each bound's "
                   "reason")
    p.set_defaults(func=cmd_params)
