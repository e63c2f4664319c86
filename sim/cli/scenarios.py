"""``pushsim scenarios``: the built-in scenarios, by name."""

from __future__ import annotations

import argparse

from rich.table import Table

from pushsim.sim.cli.common import (
    EXIT_OK,
    console,
)
from pushsim.sim.config.resources import DEFAULT_SCENARIO


def cmd_scenarios(args: argparse.Namespace) -> int:
    """List the built-in scenarios (``pushsim run NAME`` runs one)."""
    from pushsim.sim.api import builtin_scenarios

    table = Table(title="built-in scenarios (pushsim run NAME; default "
                  f"{DEFAULT_SCENARIO})", show_lines=False)
    for col in ("name", "model", "duration", "pushes", "description"):
        table.add_column(col, overflow="fold")
    for name, s in builtin_scenarios().items():
        table.add_row(name, s.model, f"{s.duration:g} s", str(len(s.push)),
                      " ".join(s.description.split()))
    console.print(table)
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``scenarios`` subcommand's options."""
    p = sub.add_parser("scenarios", help="list the built-in scenarios")
    p.set_defaults(func=cmd_scenarios)
