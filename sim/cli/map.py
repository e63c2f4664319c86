"""``pushsim map [SCENARIO]``: a push-recovery map (direction x gait phase) and LIP bounds."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from rich.table import Table
from rich.text import Text

from pushsim.sim.cli.common import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_TERMINATED,
    TOL_BOUNDS,
    BadInput,
    CellsBar,
    Terminated,
    bounded,
    console,
    err,
    load,
    note_realism_on_lip,
    output_file,
    own_folder,
    parallel_options,
    parallel_problems,
    reach_backend,
    robot_option,
    with_robot,
    write_file,
)
from pushsim.sim.config.strategy import STRATEGIES

MAX_DIRECTIONS = 360  # directions of a map: one a degree


def cmd_map(args: argparse.Namespace) -> int:
    """A push-recovery map: capability over direction x phase, against the LIP bound."""
    from pushsim.sim.experiments.pushmap import PHASES, make_map, push_step, write_map
    from pushsim.sim.experiments.pushmap import ratios as pushmap_ratios
    from pushsim.sim.robot.model import robot_body_names

    scenario = with_robot(load(args.scenario or "walk_in_place"), args.robot)
    json_path = output_file(args.json)
    phases = tuple(args.phases.split(",")) if args.phases else PHASES
    problems = [f"--phases: unknown phase {p!r}; any of {', '.join(PHASES)}"
                for p in phases if p not in PHASES]
    if not 1 <= args.directions <= MAX_DIRECTIONS:
        problems.append(f"--directions: must be 1 to {MAX_DIRECTIONS} (got {args.directions}): "
                        "one a degree at most, each a row of probes per phase")
    try:
        bounded("--tol", args.tol, *TOL_BOUNDS)
    except BadInput as exc:
        problems += exc.messages
    problems += parallel_problems(args)
    if args.body is not None and args.body not in robot_body_names():
        problems.append(f"--body: no robot body {args.body!r}; e.g. torso, pelvis")
    from pushsim.sim.experiments.probe import LIP_LIKE

    lip_like = tuple(sorted({x for x in args.lip_like.split(",") if x}))
    problems += [f"--lip-like: unknown setting {x!r}; any of {', '.join(LIP_LIKE)}"
                 for x in lip_like if x not in LIP_LIKE]
    try:
        push_step(scenario)
    except ValueError as exc:
        problems.append(str(exc))
    if problems:
        raise BadInput(problems)
    reach_backend(args, args.jobs or os.cpu_count() or 1)
    # the robot is pushed on the torso unless told; the two-LIP model at its point mass
    body = args.body or ("torso" if args.model == "mujoco" else None)
    robot = "" if scenario.robot.preset == "ideal" else "_" + scenario.robot.preset
    out = Path(args.out) if args.out else Path("runs") / scenario.name / \
        f"map_{args.model}_{args.strategy}{robot}" \
        f"{'' if body is None or (args.model, body) == ('mujoco', 'torso') else '_' + body}" \
        f"{''.join('_robot_' + x for x in lip_like) if args.model == 'lip' else ''}" \
        f"{'' if args.profile == 'half_sine' else '_' + args.profile}"
    note_realism_on_lip(scenario, args.model)
    kw = dict(scenario=scenario, strategy=args.strategy, directions=args.directions,
              phases=phases, tol=args.tol, jobs=args.jobs, backend=args.backend,
              address=args.address, regimes=args.regimes, lip_like=lip_like,
              profile=args.profile)
    from pushsim.sim.outputs.folder import MAP_MARKER, MAP_OUTPUTS

    folder = own_folder(out, MAP_MARKER, MAP_OUTPUTS, "pushsim map")
    main_map = "two-LIP map" if args.model == "lip" else "robot map"
    kept = {"map": main_map, "done": 0, "total": 0}

    def counted(bar, name):
        def progress(done: int, total: int) -> None:
            kept.update(map=name, done=done, total=total)
            bar(done, total)
        return progress

    lip = lip_at = None
    try:
        if args.model == "mujoco" and not args.no_lip:  # the LIP maps beside it: seconds each
            with CellsBar(f"{scenario.name} two-LIP map") as bar:
                lip = make_map(model="lip", out=out, progress=counted(bar, "two-LIP map"), **kw)
            with CellsBar(f"{scenario.name} two-LIP map, at the {body}'s height") as bar:
                lip_at = make_map(model="lip", out=out, body=body, **kw,
                                  progress=counted(bar, f"two-LIP map at the {body}'s height"))
        with CellsBar(f"{scenario.name} {args.model} map") as bar:
            result = make_map(model=args.model, out=out, body=body, **kw,
                              progress=counted(bar, main_map))
    except (KeyboardInterrupt, Terminated) as exc:
        folder.release()
        err.print(f"interrupted: cells kept: {kept['done']} of {kept['total']} of the "
                  f"{kept['map']} in {out / 'cells'}; run the same "
                  f"command again to resume")
        return EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED
    except BaseException:
        folder.release()
        raise
    paths = write_map(result, out, lip, lip_at)
    folder.finish()
    where = (f"on the {body}" if args.model == "mujoco" else
             "at the point mass" if body is None else f"at the {body}'s height")
    beside = f" (two-LIP model at its CoM; at the {body}'s height)" if lip is not None else ""
    table = Table(title=f"{scenario.name} ({args.model}, {args.strategy}), step "
                  f"{result.meta['step']}: largest 50 ms push {where} survived{beside}"
                  f" / LIP bound [N·s]; {result.meta['wall_time']:g} s")
    table.add_column("direction")
    for ph in phases:
        table.add_column(ph, justify="right")
    for angle in sorted({c["angle"] for c in result.cells}):
        name = next(c["name"] for c in result.cells if c["angle"] == angle)
        row = [f"{angle:g}° " + name.replace("toward the ", "").replace(" side", "")]
        for ph in phases:
            c = result.cell(ph, angle)
            if c is None or c.get("status") != "done":
                row.append(Text("failed", "red"))
                continue
            refs = [m.cell(ph, angle) for m in (lip, lip_at) if m is not None]
            extra = "; ".join(f"{r['survived']:.1f}" for r in refs if r and r.get("survived"))
            row.append(f"{c['survived']:.1f}{f' ({extra})' if extra else ''} / "
                       f"{c['lip_bound']['steps']:.1f}")
        table.add_row(*row)
    console.print(table)
    for name, other in (("at its CoM", lip), (f"at the {body}'s height", lip_at)):
        if other is not None:
            r = pushmap_ratios(result, other)
            if r["n"]:
                console.print(f"robot / two-LIP model pushed {name}: mean {100 * r['mean']:.0f} %, "
                              f"{100 * r['min']:.0f}-{100 * r['max']:.0f} %; cells >= 80 %: "
                              f"{r['at_least_80']} of {r['n']}, >= 90 %: {r['at_least_90']}")
    if result.meta["failed_cells"]:
        console.print(Text.assemble(("failed cells", "red"), f": {result.meta['failed_cells']}"))
        reasons = dict.fromkeys(c.get("reason", "") for c in result.cells
                                if c.get("status") == "failed")
        for reason in reasons:  # each distinct error once, its last line first
            last = reason.strip().splitlines()[-1] if reason.strip() else "no reason given"
            console.print(Text.assemble(("why", "red"), f": {last}"))
    if json_path is not None:
        write_file(json_path, json.dumps({**result.meta, "cells": result.cells},
                                              indent=1) + "\n")
    console.print(f"wrote {paths[0]}, {paths[1]} and {len(paths) - 2} figures")
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``map`` subcommand's options."""
    p = sub.add_parser("map", help="push-recovery map: capability over direction x gait phase, "
                       "against the LIP bound")
    p.add_argument("scenario", nargs="?", metavar="SCENARIO",
                   help="its gait (default walk_in_place; e.g. walk_forward for 0.3 m/s)")
    p.add_argument("--model", choices=("lip", "mujoco"), default="lip",
                   help="the two-LIP model (default; seconds a map) or the whole-body robot "
                   "(minutes; the two-LIP maps are drawn beside it)")
    p.add_argument("--strategy", choices=STRATEGIES, default="full",
                   help="the push-recovery strategy (pushsim run --help)")
    p.add_argument("--directions", type=int, default=8, metavar="N",
                   help="evenly spaced from forward, relative to the heading (default 8)")
    p.add_argument("--phases", default=None, metavar="P[,P...]",
                   help="any of ds, ss_start, ss_mid, ss_late (default all four)")
    p.add_argument("--tol", type=float, default=1.0, help="bisection bracket [N*s] (default 1)")
    p.add_argument("--body", default=None, metavar="BODY",
                   help="the robot body pushed, at its CoM (default torso, 0.29 m above the "
                   "robot's CoM; pelvis is at its height); on --model lip the body whose "
                   "height the two-LIP model is pushed at (default: at its CoM)")
    p.add_argument("--regimes", action="store_true",
                   help="also bisect the none -> zmp and zmp -> footstep thresholds per cell")
    parallel_options(p, "cells")
    p.add_argument("--out", metavar="DIR",
                   help="output folder (default runs/<scenario>/map_<model>_<strategy>/)")
    p.add_argument("--no-lip", action="store_true",
                   help="with --model mujoco, skip the two-LIP maps drawn beside it")
    p.add_argument("--lip-like", default="", metavar="S[,S...]",
                   help="the robot's planner settings the two-LIP model takes: margins (it "
                   "plans and saturates its ZMP in the robot's soles, 3 cm and 5 mm inside, "
                   "not the full ones), delay (each plan applied 10 ms after it was asked "
                   "for, as the robot's planner process's, not at once), legs (its legs carry the "
                   "robot's angular momentum, measured on the IK, as its swing foot and CoM move)")
    p.add_argument("--profile", choices=("half_sine", "constant"), default="half_sine",
                   help="the pushes' profile over their 50 ms (default the half sine); "
                        "constant as IHMC's push tests apply it")
    p.add_argument("--json", metavar="PATH", help="also write the cells as JSON here")
    robot_option(p)
    p.set_defaults(func=cmd_map)
