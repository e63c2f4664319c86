"""``pushsim ablate SCENARIO``: each push alone under each strategy."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rich.table import Table
from rich.text import Text

from pushsim.sim.cli.common import (
    EXIT_EXPECTATION,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_TERMINATED,
    BadInput,
    Terminated,
    console,
    err,
    load,
    note_realism_on_lip,
    own_folder,
    robot_option,
    with_robot,
)
from pushsim.sim.config.strategy import STRATEGIES
from pushsim.sim.robot.model import MASS


def cmd_ablate(args: argparse.Namespace) -> int:
    """Each push alone under each strategy; exit 0/1 by the scenario's [expect.ablation]."""
    from dataclasses import asdict

    from pushsim.sim.experiments.ablate import ablate, check, figure

    scenario = with_robot(load(args.scenario), args.robot)
    if not scenario.push:
        raise BadInput([f"{args.scenario}: no [[push]] to ablate"])
    if args.jobs is not None and args.jobs < 1:
        raise BadInput([f"--jobs: must be >= 1 (got {args.jobs})"])
    model = args.model or scenario.model
    note_realism_on_lip(scenario, model)
    out = Path(args.out) if args.out else Path("runs") / scenario.name / "ablation"
    strategies = STRATEGIES if args.strategies is None else \
        tuple(dict.fromkeys(x.strip() for x in args.strategies.split(",")))
    unknown = [x for x in strategies if x not in STRATEGIES]
    if unknown or not strategies:
        raise BadInput([f"--strategies: one or more of {', '.join(STRATEGIES)}, comma "
                        f"separated (got {args.strategies!r})"])
    n = len(scenario.push) * len(strategies)
    done = []

    def progress(o) -> None:
        done.append(o)
        p = scenario.push[o.index]
        err.print(f"  [{len(done)}/{n}] {o.strategy:10s} {p.magnitude:6.2f} N·s: "
                  + ("survived" if o.survived else f"fell at {o.fall_time:.2f} s"))

    from pushsim.sim.outputs.folder import ABLATION_MARKER, ABLATION_OUTPUTS

    folder = own_folder(out, ABLATION_MARKER, ABLATION_OUTPUTS, "pushsim ablate")
    try:
        outcomes = ablate(scenario, model, strategies, jobs=args.jobs, progress=progress)
    except (KeyboardInterrupt, Terminated) as exc:
        folder.release()
        err.print(f"interrupted after {len(done)} of {n} runs; nothing kept ({out} is marked "
                  f"incomplete: {ABLATION_MARKER})")
        return EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED
    except BaseException:
        folder.release()
        raise
    table = Table(title=f"{scenario.name} ({model}): each push alone")
    table.add_column("J [N·s]")
    table.add_column("Δv [m/s]")
    for s in strategies:
        table.add_column(s)
    mass = MASS  # both models
    for i, p in enumerate(scenario.push):
        cells = []
        for o in (o for o in outcomes if o.index == i):
            cells.append(f"survived ({o.response})" if o.survived else Text("fell", "red"))
        table.add_row(f"{p.magnitude:g}", f"{p.magnitude / mass:.3f}", *cells)
    console.print(table)
    failed = check(scenario, outcomes)
    result = {"scenario": scenario.name, "model": model,
              "pushes": [{"t": p.start, "impulse": p.magnitude, "direction": list(p.direction),
                          "delta_v": round(p.magnitude / mass, 4)} for p in scenario.push],
              "runs": [asdict(o) for o in outcomes],
              "expectations": {"held": not failed, "failed": failed}}
    (out / "ablation.json").write_text(json.dumps(result, indent=2) + "\n")
    png = figure(scenario, outcomes, out / "ablation.png")
    for f in failed:
        console.print(Text.assemble(("expectation failed", "red"), f": {f}"))
    if scenario.expect.ablation is not None and not failed:
        console.print("expectations: held")
    folder.finish()
    console.print(f"wrote {out / 'ablation.json'} and {png}")
    return EXIT_OK if not failed else EXIT_EXPECTATION


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``ablate`` subcommand's options."""
    p = sub.add_parser("ablate", help="each push of a scenario alone, under each strategy: "
                       "which survives which impulse")
    p.add_argument("scenario", metavar="SCENARIO", help="a TOML file or a built-in name")
    p.add_argument("--model", choices=("mujoco", "lip"), default=None,
                   help="default: the scenario's `model`")
    p.add_argument("--out", metavar="DIR", help="output folder (default runs/<name>/ablation/)")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="runs in parallel (default: one per core)")
    p.add_argument("--strategies", default=None, metavar="S,...",
                   help="only these strategies, comma separated (default: all)")
    robot_option(p)
    p.set_defaults(func=cmd_ablate)
