"""``pushsim protocol ihmc``: IHMC's push-recovery CI tests, bisected, beside Atlas's."""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from rich.table import Table

from pushsim.sim.cli.common import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_TERMINATED,
    BadInput,
    Terminated,
    bounded,
    console,
    err,
    output_file,
    own_folder,
    parallel_options,
    parallel_problems,
    reach_backend,
    robot_option,
    write_file,
)
from pushsim.sim.config.scenario import Preset
from pushsim.sim.config.strategy import STRATEGIES
from pushsim.sim.experiments.protocol import JITTER


def cmd_protocol(args: argparse.Namespace) -> int:
    """Each of IHMC's push tests: the largest change of velocity all its pushes survive."""
    from pushsim.sim.experiments.protocol import IHMC, TESTS, figure, run_protocol
    from pushsim.sim.outputs.folder import PROTOCOL_MARKER, PROTOCOL_OUTPUTS
    from pushsim.sim.plants.lip import LipParams
    from pushsim.sim.robot.model import MASS

    json_path = output_file(args.json)
    problems = []
    try:
        bounded("--tol", args.tol, 0.005, 0.5, "(a share of Atlas's Δv)", "from half a "
                "percent to half of Atlas's figure")
    except BadInput as exc:
        problems += exc.messages
    if not 1 <= args.spread <= 50:
        problems.append(f"--spread: from 1 (IHMC's timing only) to 50 variants (got "
                        f"{args.spread})")
    names = tuple(t.name for t in IHMC) if args.tests is None else \
        tuple(dict.fromkeys(x.strip() for x in args.tests.split(",") if x.strip()))
    problems += [f"--tests: unknown test {n!r}; any of {', '.join(TESTS)}"
                 for n in names if n not in TESTS]
    if not names:
        problems.append(f"--tests: one or more of {', '.join(TESTS)}, comma separated")
    problems += parallel_problems(args)
    if problems:
        raise BadInput(problems)
    jobs = args.jobs or os.cpu_count() or 1
    reach_backend(args, jobs)
    robot: Preset = args.robot or "ideal"
    out = Path(args.out) if args.out else Path("runs") / "protocol" / \
        f"ihmc_{args.model}_{args.strategy}{'' if robot == 'ideal' else '_' + robot}" \
        f"{'' if args.profile == 'constant' else '_' + args.profile}" \
        f"{'' if args.spread == 1 else f'_spread{args.spread}'}"
    folder = own_folder(out, PROTOCOL_MARKER, PROTOCOL_OUTPUTS, "pushsim protocol")
    what = "the two-LIP model" if args.model == "lip" else "the whole-body robot"
    tasks = len(names) * args.spread
    each = "" if args.spread == 1 else f" in {args.spread} variants of the pushes' starts " \
        f"(IHMC's and moved within ±{JITTER:g} of the swing)"
    err.print(f"IHMC's push protocol on {what}, strategy {args.strategy}, {args.profile} "
              f"pushes: {len(names)} tests{each}, each a bisection to {args.tol:g} of "
              f"Atlas's Δv, {min(jobs, tasks)} at a time")
    finished: list[str] = []

    def done(r: dict) -> None:
        finished.append(r["test"])
        which = "" if args.spread == 1 else f" variant {r['variant']:2d}"
        err.print(f"  [{len(finished)}/{tasks}] {r['test']:13s}{which} Δv {r['dv']:.3f} m/s "
                  f"({r['of_atlas']:.2f} of Atlas's {r['atlas']:g}; {len(r['probes'])} runs, "
                  f"{r['wall_time']:.0f} s)")

    wall0 = time.perf_counter()
    try:
        results = run_protocol(names, args.model, args.strategy, args.tol, args.profile, robot,
                               jobs, args.backend, args.address, done, args.spread)
    except (KeyboardInterrupt, Terminated) as exc:
        folder.release()
        err.print(f"interrupted after {len(finished)} of {tasks} bisections; nothing kept "
                  f"({out} is marked incomplete: {PROTOCOL_MARKER})")
        return EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED
    except BaseException:
        folder.release()
        raise
    table = Table(title=f"IHMC's push protocol, {what} ({args.strategy}, {args.profile}): the "
                  "largest Δv whose every push is survived")
    spread_cols = ("median", "range") if args.spread > 1 else ()
    for col in ("test", "Δv survived [m/s]", "falls at [m/s]", "LIP bound [m/s]",
                "Atlas [m/s]", "Valkyrie [m/s]", "of Atlas", *spread_cols):
        table.add_column(col)
    for r in results:
        sp = r.get("spread")
        table.add_row(r["test"], f"{r['dv']:.3f}",
                      "none up to the bound" if r["failed_dv"] is None else f"{r['failed_dv']:.3f}",
                      f"{r['lip_bound']['dv']:.3f}",
                      f"{r['atlas']:g}", "-" if r["valkyrie"] is None else f"{r['valkyrie']:g}",
                      f"{r['of_atlas']:.2f}",
                      *((f"{sp['median']:.2f}", f"{sp['min']:.2f}-{sp['max']:.2f}") if sp
                        else ()))
    console.print(table)
    lip = LipParams()
    doc = {"protocol": "ihmc", "model": args.model, "strategy": args.strategy,
           "profile": args.profile, "robot": robot, "tol": args.tol, "backend": args.backend,
           "spread": args.spread, "jobs": min(jobs, tasks),
           "wall_time": round(time.perf_counter() - wall0, 2),
           "robot_size": {"mass": MASS, "com_height": lip.height},
           "source": "ihmc-open-robotics-software: AvatarQuickPushRecoveryWalkingTest, "
                     "AvatarLongPushRecoveryWalkingTest and the Atlas and Valkyrie subclasses",
           "tests": results}
    text = json.dumps(doc, indent=1) + "\n"
    write_file(out / "protocol.json", text)
    png = figure({f"{what} ({args.strategy})": results}, out / "protocol.png",
                 f"IHMC's push tests ({args.profile} pushes) beside IHMC's CI figures")
    if json_path is not None:
        write_file(json_path, text)
    scenarios = write_scenarios(results, out / "scenarios", args)
    folder.finish()
    console.print(f"wrote {out / 'protocol.json'} and {png}")
    if scenarios:
        console.print(f"each test at its threshold and where it fell: {out / 'scenarios'}/ "
                      f"({len(scenarios)} files); to watch one: pushsim run "
                      f"{scenarios[-1]} --strategy {args.strategy}")
    return EXIT_OK


def write_scenarios(results: list[dict], folder: Path, args: argparse.Namespace) -> list[Path]:
    """Each test as a scenario file at its threshold and at the scale that fell.

    ``ihmc_<test>_survives.toml`` holds the pushes at the largest scale survived (none when
    even the smallest probe fell), ``ihmc_<test>_falls.toml`` at the bisection's failed
    scale (none when no probe fell), each with its outcome in ``[expect]``: ``pushsim run``
    on one (the file names the protocol's ``--model``; give its ``--strategy``) repeats that
    probe, bit for bit in lockstep mode, checks the outcome and logs it for the viewer.
    """
    from pushsim.sim.experiments.protocol import TESTS, scenario_table, scenario_toml

    folder.mkdir(exist_ok=True)
    written = []
    for r in results:
        test = TESTS[r["test"]]
        for kind, scale in (("survives", r["scale"] if r["scale"] > 0 else None),
                            ("falls", r["failed_scale"])):
            if scale is None:
                continue
            path = folder / f"ihmc_{test.name}_{kind}.toml"
            table = scenario_table(test, scale, r["profile"], r["robot"])
            table["name"] = path.stem
            table["model"] = args.model
            table["expect"] = {"fall": kind == "falls"}  # pushsim run checks the probe repeats
            comment = (f"IHMC's {test.source} at {scale:g} x Atlas's {test.atlas:g} m/s "
                       f"(dv {scale * test.atlas:.4g} m/s): {args.model}, strategy "
                       f"{args.strategy}, {kind} in pushsim protocol ihmc.\n"
                       "Written by pushsim protocol ihmc; pushsim run repeats the probe.")
            write_file(path, scenario_toml(table, comment))
            written.append(path)
    return written


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``protocol`` subcommand's options."""
    p = sub.add_parser("protocol", help="IHMC's push-recovery CI tests, each bisected: the "
                       "largest Δv survived, beside Atlas's and Valkyrie's CI figures")
    p.add_argument("name", choices=("ihmc",), metavar="NAME",
                   help="the protocol: ihmc (IHMC open-robotics-software's quick- and "
                        "long-push walking tests)")
    p.add_argument("--model", choices=("lip", "mujoco"), default="lip",
                   help="the two-LIP model (default; minutes) or the whole-body robot")
    p.add_argument("--strategy", choices=STRATEGIES, default="full",
                   help="the push-recovery strategy (pushsim run --help)")
    p.add_argument("--tests", default=None, metavar="T[,T...]",
                   help="only these tests (default all: inward, outward, backward, forward "
                        "and the long pushes long_inward ... long_forward)")
    p.add_argument("--tol", type=float, default=0.05,
                   help="bisection bracket, as a share of Atlas's Δv (default 0.05)")
    p.add_argument("--profile", choices=("constant", "half_sine"), default="constant",
                   help="the pushes' profile: IHMC's constant force (default) or the half "
                        "sine of the same impulse and length")
    parallel_options(p, "tests")
    p.add_argument("--out", metavar="DIR",
                   help="output folder (default runs/protocol/ihmc_<model>_<strategy>/)")
    p.add_argument("--json", metavar="PATH", help="also write protocol.json here")
    p.add_argument("--spread", type=int, default=1, metavar="N",
                   help="bisect each test in N variants of its pushes' starts: IHMC's, and "
                        f"N-1 each moved within ±{JITTER:g} of the swing; reports the thresholds' "
                        "median and range (default 1: IHMC's timing only)")
    robot_option(p)
    p.set_defaults(func=cmd_protocol)
