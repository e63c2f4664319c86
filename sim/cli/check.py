"""``pushsim check SCENARIO...``: validate scenario files, every bad one reported."""

from __future__ import annotations

import argparse

from pushsim.sim.cli.common import (
    EXIT_OK,
    BadInput,
    console,
)
from pushsim.sim.config.scenario import ScenarioError, load_scenario


def cmd_check(args: argparse.Namespace) -> int:
    """Validate scenario files; report every bad one, not only the first."""
    problems: list[str] = []
    for path in args.scenarios:
        try:
            s = load_scenario(path)
        except ScenarioError as exc:
            problems += exc.messages
            continue
        steps = "walks to the end" if s.gait.steps is None else f"{s.gait.steps} steps"
        pushes = f"{len(s.push)} push" + ("" if len(s.push) == 1 else "es")
        console.print(f"ok  {path}  ({s.name}: {s.duration:g} s, {steps}, {pushes})")
    if problems:
        raise BadInput(problems)
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``check`` subcommand's options."""
    p = sub.add_parser("check", help="validate scenario files")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                   help="TOML files, or built-in scenarios' names")
    p.set_defaults(func=cmd_check)
