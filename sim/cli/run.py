"""``pushsim run [SCENARIO]``: one run, its folder written, its verdict printed."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from rich.table import Table
from rich.text import Text

from pushsim.sim.cli.common import (
    EXIT_EXPECTATION,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_TERMINATED,
    BadInput,
    RunProgress,
    Terminated,
    console,
    err,
    load,
    note_realism_on_lip,
    robot_option,
    with_robot,
)
from pushsim.sim.cli.render import render_video
from pushsim.sim.config.resources import DEFAULT_SCENARIO
from pushsim.sim.config.strategy import STRATEGIES
from pushsim.sim.outputs.fall import why_lines


def cmd_run(args: argparse.Namespace) -> int:
    """Run a scenario; write its folder; exit 0/1 by its [expect] table (3: no video here)."""
    from pushsim.sim.api import run

    scenario = with_robot(load(args.scenario or DEFAULT_SCENARIO), args.robot)
    model = args.model or scenario.model
    note_realism_on_lip(scenario, model)
    if args.video and model != "mujoco":
        raise BadInput([f"--video: only the whole-body robot is drawn (this run's model is "
                        f"{model!r})"])
    out = Path(args.out) if args.out is not None else Path("runs") / scenario.name
    try:  # before the run: its records go there as it runs (pushsim.sim.plants.spool)
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BadInput([f"--out {out}: cannot make the run's folder ({e.strerror})"]) from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise BadInput([f"--out {out}: the run's folder is not writable"])
    from pushsim.sim.outputs.folder import MARKER, FolderBusyError

    progress = RunProgress(scenario)
    try:
        with progress as tick:
            result = run(scenario, model, args.strategy, log=not args.no_log, out=out,
                         planner=args.planner, progress=tick)
    except FolderBusyError as exc:
        raise BadInput([str(exc)]) from None
    except (KeyboardInterrupt, Terminated) as exc:
        code = EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED
        err.print(f"interrupted at t = {progress.last:.1f} s of {scenario.duration:g} s: {out} is "
                  f"marked incomplete ({MARKER}); run it again to replace it")
        return code
    assert result.out is not None  # run() always writes its folder
    print_report(result.summary, result.out, result.files["figures"])
    code = EXIT_OK if result.held else EXIT_EXPECTATION
    if args.video:  # after everything else is on disk
        return render_video(result.out) or code
    return code


LATE_SHARE_HELD = 0.001  # realtime held: at most this share of the control ticks late


def realtime_lines(summary: dict) -> list[str]:
    """What ``pushsim run --planner realtime`` says of its clock (none in the other modes).

    How many control ticks started late, the worst lateness, the paced loop's own
    real-time factor and the plan latency; when more than ``LATE_SHARE_HELD`` of the ticks
    were late, a warning that this machine did not hold real time, with the control
    tick's median against its period (a tick is late a whole period after its time,
    ``late['tolerance_ms']``; rich markup).
    """
    tick = summary.get("control_tick_ms") or {}
    late = tick.get("late")
    if not late:
        return []
    latency = summary.get("planner", {}).get("latency_ms") or {}
    loop = late.get("loop_realtime_factor")
    lines = [f"realtime: {late['late_ticks']} of {late['ticks']} control ticks started late "
             f"({100 * late['late_share']:.2f} %, more than {late['tolerance_ms']:g} ms after "
             f"their time; worst {late['worst_ms']:.1f} ms)"
             + (f"; the paced loop held {loop:.3f} of real time" if loop is not None else "")
             + (f"; plan latency median {latency['median']} ms, p99 {latency['p99']} ms"
                if "p99" in latency else "")]
    if late["late_share"] > LATE_SHARE_HELD:
        lines.append(f"[yellow]this machine did not hold real time[/yellow]: the control tick "
                     f"alone takes {tick['median']} ms (median) of its {late['tolerance_ms']:g} ms "
                     f"period, the physics and the planner's messages come on top; "
                     f"`--planner lockstep` (the default) runs the same robot on any machine, "
                     f"bit for bit")
    return lines


def print_report(summary: dict, out: Path, figures: list[Path]) -> None:
    """The verdict, the planner's counts, the push table, why it fell, the expectations."""
    verdict = (Text.assemble(("FELL", "bold red"), f" at t = {summary['fall_time']:.3f} s: "
                             f"{summary['fall_reason']}") if summary["fell"]
               else Text("no fall", "bold green"))
    pl = summary["planner"]
    console.print(Text.assemble(f"{summary['scenario']} ({summary['model']}): ", verdict,
                                f"; {summary['steps_taken']} steps; sim "
                                f"{summary['sim_time']:g} s in {summary['wall_time']:.1f} s"))
    console.print(f"planner {pl['solver']}: {pl['replans']} re-plans, {pl['failures']} not solved "
                  f"({pl['relaxed']} relaxed, {pl['kept_previous']} kept the previous plan"
                  + (f"; {pl['capped']} with a solve stopped at its iteration limit"
                  if pl.get('capped') else "")
                  + f"); QP median {pl['qp_solve_ms']['median']} ms, cycle median "
                  f"{pl['cycle_ms']['median']} ms")
    if summary["pushes"]:
        # units under the names: the table fits 80 columns (a pipe, a narrow terminal)
        table = Table(title="pushes (virtual ZMP and ZMP shift along the push)")
        for col in ("t\n[s]", "J\n[N·s]", "Δv\n[m/s]", "response", "virt\n[mm]",
                    "ΔZMP\n[mm]", "Δfoot x,y\n[mm]", "ok"):
            table.add_column(col, no_wrap=True, justify="right")
        for p in summary["pushes"]:
            mm = lambda v: "-" if v is None else f"{1e3 * v:.1f}"  # noqa: E731
            change = p.get("footstep_change")
            table.add_row(f"{p['t']:g}", f"{p['impulse']:g}", f"{p['delta_v']:.3f}",
                          str(p.get("response")), mm(p.get("max_virtual_zmp")),
                          mm(p.get("max_zmp_reference_shift")),
                          "-" if change is None else f"{1e3 * change[0]:.0f},{1e3 * change[1]:.0f}",
                          "yes" if p["survived"] else Text("no", "red"))
        console.print(table)
    for line in why_lines(summary.get("fall_analysis")):
        console.print(line, highlight=False, markup=False)
    for line in realtime_lines(summary):  # rich markup of its own, numbers only
        console.print(line, highlight=False, markup=True)
    exp = summary["expectations"]
    if not exp.get("checked", True):
        console.print(f"expectations: not checked (strategy {summary['strategy']}; [expect] "
                      "describes the paper's strategy)", markup=False)
    elif exp["held"]:
        console.print("expectations: held")
    for f in exp["failed"]:
        console.print(Text.assemble(("expectation failed", "red"), f": {f}"))
    console.print(f"wrote {out / 'summary.json'} and {len(figures)} figures in {out / 'figures'}")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``run`` subcommand's options."""
    p = sub.add_parser("run", help=f"run a scenario (default: the built-in {DEFAULT_SCENARIO})")
    p.add_argument("scenario", nargs="?", metavar="SCENARIO",
                   help="a TOML file, or a built-in scenario's name (`pushsim scenarios`)")
    p.add_argument("--out", metavar="DIR", help="output folder (default runs/<scenario name>/)")
    p.add_argument("--model", choices=("mujoco", "lip"), default=None,
                   help="whole-body MuJoCo robot or the paper's two-LIP error model "
                   "(default: the scenario's `model`, else mujoco)")
    p.add_argument("--no-log", action="store_true", help="do not write run.rrd")
    p.add_argument("--strategy", choices=STRATEGIES, default="full",
                   help="full (the paper; default), zmp (footstep optimization off) or "
                   "stabilizer (no re-planning): ablations; hip: full plus the upper body's "
                   "angular momentum, timing: hip plus step timing, timing+crossover: "
                   "timing plus crossover steps; reach (the legs' step region), fast "
                   "(0.2 s swings, only sped up), all (every layer, and the CoM's height held "
                   "before the swing sole in the IK), capture (all plus "
                   "multi-step capture) (beyond the paper); "
                   "[expect] is then not checked")
    p.add_argument("--planner", choices=("lockstep", "realtime", "inprocess"),
                   default="lockstep", help="planner process mode (mujoco model; default "
                   "lockstep: deterministic)")
    p.add_argument("--video", action="store_true",
                   help="also write run.mp4 (headless, MuJoCo's renderer) and add it to run.rrd")
    robot_option(p)
    p.set_defaults(func=cmd_run)
