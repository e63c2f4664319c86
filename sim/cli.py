"""The ``pushsim`` command line: one small function per subcommand.

Exit codes (DESIGN.md): 0 ran and every ``[expect]`` entry held; 1 ran but an
expectation failed; 2 bad input (message names file, field and problem; no
traceback; nothing written); 3 not possible on this machine (``view`` without a
display, ``--video`` or ``render`` without a GL backend; results written first).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import cast

from rich.console import Console
from rich.markup import escape
from rich.table import Table
from rich.text import Text

from pushsim.sim.model import MASS, ModelNotFoundError, model_info
from pushsim.sim.outputs.fall import why_lines
from pushsim.sim.resources import DEFAULT_SCENARIO
from pushsim.sim.scenario import Scenario, ScenarioError, load_scenario
from pushsim.sim.strategy import STRATEGIES, Strategy

EXIT_OK, EXIT_EXPECTATION, EXIT_BAD_INPUT, EXIT_NOT_HERE = 0, 1, 2, 3

_err = Console(stderr=True, highlight=False)
_out = Console(highlight=False)


class BadInput(Exception):
    """Raised by a subcommand for input it refuses; printed without traceback, exit 2."""

    def __init__(self, messages: Sequence[str]):
        super().__init__("\n".join(messages))
        self.messages = list(messages)


def _load(path: str | Path) -> Scenario:
    try:
        return load_scenario(path)
    except ScenarioError as exc:
        raise BadInput(exc.messages) from None


def _with_robot(scenario: Scenario, preset: str | None) -> Scenario:
    """The scenario with ``--robot``'s preset in force (None: its own [robot] preset).

    The scenario's explicit [robot] and [sensors] fields still override the preset.
    """
    if preset is None or preset == scenario.robot.preset:
        return scenario
    return scenario.replace(robot={**scenario.robot.model_dump(), "preset": preset})


def _note_realism_on_lip(scenario: Scenario, model: str) -> None:
    """Say so when realism settings meet the two-LIP model, which has none of it."""
    from pushsim.sim.realism import Realism, realism_of

    if model == "lip" and realism_of(scenario) != Realism():
        _err.print("note: the two-LIP model has no sensors, links or floor: [robot], "
                   "[sensors] and [world] apply to the whole-body robot only")


def _robot_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", choices=("ideal", "realistic"), default=None,
                   help="the robot preset: ideal sensors and model, or realistic noise, "
                        "latency and mass errors (default: the scenario's [robot] preset; "
                        "ideal for capability)")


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
        _out.print(f"ok  {path}  ({s.name}: {s.duration:g} s, {steps}, {pushes})")
    if problems:
        raise BadInput(problems)
    return EXIT_OK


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
    from pushsim.sim.model import load_model

    model = load_model()
    facts = Table(title="E2-DR-class humanoid, home pose", show_header=False)
    facts.add_row("actuated DoF", f"{info.n_actuated} (+ 6 floating base)")
    facts.add_row("total mass", f"{info.mass:.2f} kg")
    facts.add_row("standing height", f"{info.height:.3f} m")
    facts.add_row("CoM (world)", "  ".join(f"{c:+.4f}" for c in info.com) + " m")
    facts.add_row("CoM ahead of ankle midpoint", f"{info.com[0] - info.ankle_midpoint[0]:+.4f} m")
    _out.print(facts)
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
    _out.print(acts)
    sens = Table(title="Sensors")
    for col in ("name", "type", "dim"):
        sens.add_column(col)
    for name, kind, dim in info.sensors:
        if not name.endswith(("_pos", "_vel")):
            sens.add_row(name, kind, str(dim))
    n_enc = sum(name.endswith(("_pos", "_vel")) for name, _, _ in info.sensors)
    sens.add_row(f"<joint>_pos, <joint>_vel ({n_enc})", "jointpos, jointvel", "1 each")
    _out.print(sens)
    return EXIT_OK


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
    _out.print(table)
    return EXIT_OK


def cmd_run(args: argparse.Namespace) -> int:
    """Run a scenario; write its folder; exit 0/1 by its [expect] table (3: no video here)."""
    from pushsim.sim.api import run

    scenario = _with_robot(_load(args.scenario or DEFAULT_SCENARIO), args.robot)
    model = args.model or scenario.model
    _note_realism_on_lip(scenario, model)
    if args.video and model != "mujoco":
        raise BadInput([f"--video: only the whole-body robot is drawn (this run's model is "
                        f"{model!r})"])
    out = Path(args.out) if args.out is not None else Path("runs") / scenario.name
    try:  # before the run: its records go there as it runs (pushsim.sim.spool)
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BadInput([f"--out {out}: cannot make the run's folder ({e.strerror})"]) from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise BadInput([f"--out {out}: the run's folder is not writable"])
    with _progress(scenario) as tick:
        result = run(scenario, model, args.strategy, log=not args.no_log, out=out,
                     planner=args.planner, progress=tick)
    assert result.out is not None  # run() always writes its folder
    _report(result.summary, result.out, result.files["figures"])
    code = EXIT_OK if result.held else EXIT_EXPECTATION
    if args.video:  # after everything else is on disk
        return _render(result.out) or code
    return code


def _render(run_dir: Path, still: float | None = None) -> int:
    """Render run.mp4 (and add it to run.rrd), or one still; 0, or EXIT_NOT_HERE without GL."""
    from pushsim.sim.outputs.video import VideoUnavailable, add_to_rrd, render_run

    try:
        path = render_run(run_dir, progress=True, still=still)
    except VideoUnavailable as exc:
        _err.print(Text.assemble(("no video", "bold red"), f": {exc}"), soft_wrap=True)
        return EXIT_NOT_HERE
    _out.print(f"wrote {path}")
    rrd = run_dir / "run.rrd"
    if still is None and rrd.is_file():
        add_to_rrd(rrd, path, run_dir)
        _out.print(f"added it to {rrd} (entity /video)")
    return EXIT_OK


def cmd_render(args: argparse.Namespace) -> int:
    """run.mp4 of a finished whole-body run, from its trace.npz (and into its run.rrd)."""
    run_dir = Path(args.run_dir)
    missing = [n for n in ("trace.npz", "scenario.json") if not (run_dir / n).is_file()]
    if missing:
        raise BadInput([f"{run_dir}: not a run folder (no {', '.join(missing)}; `pushsim run` "
                        "writes them)"])
    from pushsim.sim.outputs.video import check_renderable

    problem = check_renderable(run_dir)
    if problem is not None:
        raise BadInput([f"{run_dir}: {problem}"])
    return _render(run_dir, args.still)


class _progress:
    """A rich progress bar over simulated time (plain lines when not on a terminal)."""

    def __init__(self, scenario: Scenario):
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        self._bar = Progress(TextColumn(f"{scenario.name}"), BarColumn(),
                             TextColumn("{task.completed:.1f}/{task.total:.1f} s sim"),
                             TimeRemainingColumn(), console=_err, transient=True)
        self._total = scenario.duration

    def __enter__(self):
        self._bar.__enter__()
        task = self._bar.add_task("run", total=self._total)
        return lambda t: self._bar.update(task, completed=t)

    def __exit__(self, *exc):
        return self._bar.__exit__(*exc)


LATE_SHARE_HELD = 0.001  # realtime held: at most this share of the control ticks late (#16)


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


def _report(summary: dict, out: Path, figures: list[Path]) -> None:
    verdict = (f"[bold red]FELL[/bold red] at t = {summary['fall_time']:.3f} s: "
               f"{summary['fall_reason']}" if summary["fell"]
               else "[bold green]no fall[/bold green]")
    pl = summary["planner"]
    _out.print(f"{summary['scenario']} ({summary['model']}): {verdict}; "
               f"{summary['steps_taken']} steps; sim {summary['sim_time']:g} s in "
               f"{summary['wall_time']:.1f} s")
    _out.print(f"planner {pl['solver']}: {pl['replans']} re-plans, {pl['failures']} not solved "
               f"({pl['relaxed']} relaxed, {pl['kept_previous']} kept the previous plan"
               + (f"; {pl['capped']} with a solve stopped at its iteration limit"
                  if pl.get('capped') else "")
               + f"); QP median {pl['qp_solve_ms']['median']} ms, cycle median "
               f"{pl['cycle_ms']['median']} ms")
    if summary["pushes"]:
        table = Table(title="pushes (virtual ZMP and ZMP shift along the push)")
        for col in ("t [s]", "J [N·s]", "Δv [m/s]", "response", "virt [mm]", "ΔZMP [mm]",
                    "Δfoot x,y [mm]", "ok"):
            table.add_column(escape(col), no_wrap=True)
        for p in summary["pushes"]:
            mm = lambda v: "-" if v is None else f"{1e3 * v:.1f}"  # noqa: E731
            change = p.get("footstep_change")
            table.add_row(f"{p['t']:g}", f"{p['impulse']:g}", f"{p['delta_v']:.3f}",
                          str(p.get("response")), mm(p.get("max_virtual_zmp")),
                          mm(p.get("max_zmp_reference_shift")),
                          "-" if change is None else f"{1e3 * change[0]:.0f},{1e3 * change[1]:.0f}",
                          "yes" if p["survived"] else "[red]no[/red]")
        _out.print(table)
    for line in why_lines(summary.get("fall_analysis")):
        _out.print(line, highlight=False, markup=False)
    for line in realtime_lines(summary):
        _out.print(line, highlight=False)
    exp = summary["expectations"]
    if exp["held"]:
        _out.print("expectations: held")
    for f in exp["failed"]:
        _out.print(f"[red]expectation failed[/red]: {f}")
    _out.print(f"wrote {out / 'summary.json'} and {len(figures)} figures in {out / 'figures'}")


def cmd_capability(args: argparse.Namespace) -> int:
    """Bisect the largest survivable push at the start of single support (or its regimes)."""
    from pushsim.planner.limits import half_sine_factor
    from pushsim.sim.experiments.capability import capability, regimes

    direction = _direction(args.direction)
    if args.regimes:
        reg = regimes(args.model, direction, progress=lambda j, r: _err.print(
            f"  probe {j:7.2f} N·s: {r}"), peak=args.peak, robot=args.robot or "ideal")
        m = MASS
        _out.print(f"none -> zmp between {reg.zmp[0]:.2f} and {reg.zmp[1]:.2f} N·s (Δv "
                   f"{reg.zmp[1] / m:.3f} m/s); zmp -> footstep between {reg.footstep[0]:.2f} "
                   f"and {reg.footstep[1]:.2f} N·s (Δv {reg.footstep[1] / m:.3f} m/s)")
        if args.json:
            Path(args.json).write_text(json.dumps(
                {"model": args.model, "peak_force": args.peak, "direction": list(direction),
                 "none_to_zmp": list(reg.zmp),
                 "zmp_to_footstep": list(reg.footstep), "probes": reg.probes}, indent=2) + "\n")
        return EXIT_OK
    # argparse's choices checked the name
    strategy = cast(Strategy, "zmp" if args.no_footsteps else args.strategy)
    cap = capability(args.model, direction, strategy, args.tol,
                     progress=lambda j, ok: _err.print(
                         f"  probe {j:7.2f} N·s: {'survived' if ok else 'fell'}"),
                     peak=args.peak, robot=args.robot or "ideal")
    # the 50 ms profile's impulse factor; a --peak push's length varies with its impulse
    factor = half_sine_factor(0.05, math.sqrt(9.81 / 0.871)) if args.peak is None else None
    lim = cap.limits
    result = {
        "model": args.model, "strategy": strategy, "robot": args.robot or "ideal",
        "footstep_optimization": strategy == "full",
        "direction": list(direction), "peak_force": args.peak,
        "survived_impulse": round(cap.survived, 3),
        "failed_impulse": round(cap.failed, 3),
        "survived_delta_v": round(cap.survived / cap.mass, 4),
        "probes": cap.probes,
        "lip_limits_kick": {"no_step": round(lim.no_step, 2), "one_step": round(lim.one_step, 2),
                            "steps": round(lim.steps, 2)},
    }
    if factor is not None:
        result["lip_limits_50ms_half_sine"] = {
            k: round(v / factor, 2) for k, v in zip(("no_step", "one_step", "steps"), lim,
                                                    strict=True)}
    _out.print(f"largest push survived: {cap.survived:.2f} N·s (Δv {cap.survived / cap.mass:.3f}"
               f" m/s); fell at {cap.failed:.2f} N·s. LIP bounds of this direction for a "
               f"kick: footholds as planned {lim.no_step:.1f}, the next landing moved "
               f"{lim.one_step:.1f}, every landing moved {lim.steps:.1f} N·s" +
               ("" if factor is None else f" (x{1 / factor:.3f} for a 50 ms half-sine push)"))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return EXIT_OK


def cmd_ablate(args: argparse.Namespace) -> int:
    """Each push alone under each strategy; exit 0/1 by the scenario's [expect.ablation]."""
    from dataclasses import asdict

    from pushsim.sim.experiments.ablate import ablate, check, figure

    scenario = _with_robot(_load(args.scenario), args.robot)
    if not scenario.push:
        raise BadInput([f"{args.scenario}: no [[push]] to ablate"])
    if args.jobs is not None and args.jobs < 1:
        raise BadInput([f"--jobs: must be >= 1 (got {args.jobs})"])
    model = args.model or scenario.model
    _note_realism_on_lip(scenario, model)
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
        _err.print(f"  [{len(done)}/{n}] {o.strategy:10s} {p.magnitude:6.2f} N·s: "
                   + ("survived" if o.survived else f"fell at {o.fall_time:.2f} s"))

    outcomes = ablate(scenario, model, strategies, jobs=args.jobs, progress=progress)
    table = Table(title=f"{scenario.name} ({model}): each push alone")
    table.add_column("J [N·s]")
    table.add_column(escape("Δv [m/s]"))
    for s in strategies:
        table.add_column(s)
    mass = MASS  # both models
    for i, p in enumerate(scenario.push):
        cells = []
        for o in (o for o in outcomes if o.index == i):
            cells.append(f"survived ({o.response})" if o.survived else "[red]fell[/red]")
        table.add_row(f"{p.magnitude:g}", f"{p.magnitude / mass:.3f}", *cells)
    _out.print(table)
    failed = check(scenario, outcomes)
    out.mkdir(parents=True, exist_ok=True)
    result = {"scenario": scenario.name, "model": model,
              "pushes": [{"t": p.t, "impulse": p.magnitude, "direction": list(p.direction),
                          "delta_v": round(p.magnitude / mass, 4)} for p in scenario.push],
              "runs": [asdict(o) for o in outcomes],
              "expectations": {"held": not failed, "failed": failed}}
    (out / "ablation.json").write_text(json.dumps(result, indent=2) + "\n")
    png = figure(scenario, outcomes, out / "ablation.png")
    for f in failed:
        _out.print(f"[red]expectation failed[/red]: {f}")
    if scenario.expect.ablation is not None and not failed:
        _out.print("expectations: held")
    _out.print(f"wrote {out / 'ablation.json'} and {png}")
    return EXIT_OK if not failed else EXIT_EXPECTATION


def cmd_map(args: argparse.Namespace) -> int:
    """A push-recovery map: capability over direction x phase, against the LIP bound."""
    from pushsim.sim.experiments.pushmap import PHASES, make_map, push_step, write_map
    from pushsim.sim.experiments.pushmap import ratios as pushmap_ratios
    from pushsim.sim.model import robot_body_names

    scenario = _with_robot(_load(args.scenario or "walk_in_place"), args.robot)
    phases = tuple(args.phases.split(",")) if args.phases else PHASES
    problems = [f"--phases: unknown phase {p!r}; any of {', '.join(PHASES)}"
                for p in phases if p not in PHASES]
    if args.directions < 1:
        problems.append(f"--directions: must be >= 1 (got {args.directions})")
    if not args.tol > 0:
        problems.append(f"--tol: must be > 0 [N*s] (got {args.tol:g})")
    if args.jobs is not None and args.jobs < 1:
        problems.append(f"--jobs: must be >= 1 (got {args.jobs})")
    if args.address and args.backend != "ray":
        problems.append("--address: only with --backend ray")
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
    if args.backend == "ray":  # refuse before anything is written
        from pushsim.sim.experiments.backends import BackendError, connect_ray

        try:
            connect_ray(args.address, args.jobs or os.cpu_count() or 1)
        except BackendError as exc:
            raise BadInput([str(exc)]) from None
    # the robot is pushed on the torso unless told; the two-LIP model at its point mass
    body = args.body or ("torso" if args.model == "mujoco" else None)
    robot = "" if scenario.robot.preset == "ideal" else "_" + scenario.robot.preset
    out = Path(args.out) if args.out else Path("runs") / scenario.name / \
        f"map_{args.model}_{args.strategy}{robot}" \
        f"{'' if body is None or (args.model, body) == ('mujoco', 'torso') else '_' + body}" \
        f"{''.join('_robot_' + x for x in lip_like) if args.model == 'lip' else ''}"
    _note_realism_on_lip(scenario, args.model)
    kw = dict(scenario=scenario, strategy=args.strategy, directions=args.directions,
              phases=phases, tol=args.tol, jobs=args.jobs, backend=args.backend,
              address=args.address, regimes=args.regimes, lip_like=lip_like)
    lip = lip_at = None
    if args.model == "mujoco" and not args.no_lip:  # the LIP maps beside it: seconds each
        with _cells_bar(f"{scenario.name} two-LIP map") as bar:
            lip = make_map(model="lip", out=out, progress=bar, **kw)
        with _cells_bar(f"{scenario.name} two-LIP map, at the {body}'s height") as bar:
            lip_at = make_map(model="lip", out=out, progress=bar, body=body, **kw)
    with _cells_bar(f"{scenario.name} {args.model} map") as bar:
        result = make_map(model=args.model, out=out, progress=bar, body=body, **kw)
    paths = write_map(result, out, lip, lip_at)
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
                row.append("[red]failed[/red]")
                continue
            refs = [m.cell(ph, angle) for m in (lip, lip_at) if m is not None]
            extra = "; ".join(f"{r['survived']:.1f}" for r in refs if r and r.get("survived"))
            row.append(f"{c['survived']:.1f}{f' ({extra})' if extra else ''} / "
                       f"{c['lip_bound']['steps']:.1f}")
        table.add_row(*row)
    _out.print(table)
    for name, other in (("at its CoM", lip), (f"at the {body}'s height", lip_at)):
        if other is not None:
            r = pushmap_ratios(result, other)
            if r["n"]:
                _out.print(f"robot / two-LIP model pushed {name}: mean {100 * r['mean']:.0f} %, "
                           f"{100 * r['min']:.0f}-{100 * r['max']:.0f} %; cells >= 80 %: "
                           f"{r['at_least_80']} of {r['n']}, >= 90 %: {r['at_least_90']}")
    if result.meta["failed_cells"]:
        _out.print(f"[red]failed cells[/red]: {result.meta['failed_cells']}")
        reasons = dict.fromkeys(c.get("reason", "") for c in result.cells
                                if c.get("status") == "failed")
        for reason in reasons:  # each distinct error once, its last line first
            last = reason.strip().splitlines()[-1] if reason.strip() else "no reason given"
            _out.print(f"[red]why[/red]: {escape(last)}")
    if args.json:
        Path(args.json).write_text(json.dumps({**result.meta, "cells": result.cells},
                                              indent=1) + "\n")
    _out.print(f"wrote {paths[0]}, {paths[1]} and {len(paths) - 2} figures")
    return EXIT_OK


class _cells_bar:
    """A rich progress bar over a map's cells (cells done, ETA)."""

    def __init__(self, title: str):
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeRemainingColumn,
        )

        self._bar = Progress(TextColumn(title), BarColumn(), MofNCompleteColumn(),
                             TextColumn("cells"), TimeRemainingColumn(), console=_err,
                             transient=True)

    def __enter__(self):
        self._bar.__enter__()
        task = self._bar.add_task("cells", total=None)
        return lambda done, total: self._bar.update(task, completed=done, total=total)

    def __exit__(self, *exc):
        return self._bar.__exit__(*exc)


NAMED_DIRECTIONS = {"forward": (1.0, 0.0, 0.0), "backward": (-1.0, 0.0, 0.0),
                    "left": (0.0, 1.0, 0.0), "right": (0.0, -1.0, 0.0)}


def _direction(text: str) -> tuple[float, float, float]:
    if text in NAMED_DIRECTIONS:
        return NAMED_DIRECTIONS[text]
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        v = ()
    if len(v) != 3 or not any(v):
        raise BadInput([f"--direction: give three numbers x,y,z, not all zero, or one of "
                        f"{', '.join(NAMED_DIRECTIONS)} (got {text!r})"])
    n = math.sqrt(sum(c * c for c in v))
    return (v[0] / n, v[1] / n, v[2] / n)


def cmd_bench(args: argparse.Namespace) -> int:
    """Planner timing along a walking-in-place LIP run with pushes; or the loop's timing."""
    if args.what == "sim":
        return _bench_sim(args)
    if args.what == "soak":
        return _bench_soak(args)
    from pushsim.sim.experiments.bench import bench_planner

    result = bench_planner(args.solver, strategy=args.strategy)
    table = Table(title=f"planner benchmark: {result['replans']} re-plans, {result['solver']}, "
                  f"strategy {result['strategy']}, {result['cpu']}")
    for col in ("", "median [ms]", "p99 [ms]", "max [ms]"):
        table.add_column(escape(col))  # a unit in brackets is rich markup otherwise
    for key, label in (("qp_solve_ms", "QP solve"), ("cycle_ms", "planner cycle")):
        s = result[key]
        table.add_row(label, f"{s['median']:.3f}", f"{s['p99']:.3f}", f"{s['max']:.3f}")
    walking = result["walking"]
    for key, label in (("qp_solve_ms", "QP solve"), ("cycle_ms", "planner cycle")):
        s = walking[key]
        table.add_row(f"{label}, walking", f"{s['median']:.3f}", f"{s['p99']:.3f}",
                      f"{s['max']:.3f}")
    if result["searched"]:
        s = result["cycle_ms_searched"]
        table.add_row("cycle, with a timing search", f"{s['median']:.3f}", f"{s['p99']:.3f}",
                      f"{s['max']:.3f}")
    _out.print(table)
    if result["strategy"] == "timing":
        c = result["candidates"]
        _out.print(f"re-timed clocks tried per re-plan: mean {c['mean']:.2f}, max {c['max']}; "
                   f"{result['searched']} re-plans searched, {result['retimed_steps']} steps "
                   f"re-timed")
    _out.print(f"walking: {walking['replans']} of the re-plans, at {walking['speed']:g} m/s with "
               f"pushes of {', '.join(f'{j:g}' for j in walking['impulses'])} N·s, "
               f"{walking['failures']} not solved strictly")
    it = result["iterations"]
    _out.print(f"iterations (all solves of a re-plan) median {it['median']}, p99 {it['p99']}, "
               f"max {it['max']}; failures {result['failures']} (relaxed {result['relaxed']}, "
               f"kept previous {result['kept_previous']}); re-plans with a solve at its "
               f"iteration limit {result['capped']}")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return EXIT_OK


def _bench_sim(args: argparse.Namespace) -> int:
    from pushsim.sim.experiments.bench import SIM_PUSH, SIM_STEPS, WALK_SPEED, bench_sim

    _out.print(f"bench sim: bare physics, then {SIM_STEPS} steps forward at {WALK_SPEED:g} m/s "
               f"with a {SIM_PUSH[1]:g} N·s push, the whole loop and run.rrd ...")
    r = bench_sim()
    table = Table(title=f"loop benchmark: {r['sim_time_s']} s simulated, {r['cpu']}, "
                  f"{r['cores']} cores")
    for col in ("", "value"):
        table.add_column(col)
    table.add_row("real-time factor, whole run (log on)", f"{r['rtf']:.3f}")
    table.add_row("real-time factor, bare physics", f"{r['physics_rtf']:.2f}")
    table.add_row("ratio (the figure to track)", f"{r['ratio']:.4f}")
    t = r["tick_ms"]
    table.add_row(escape("control tick median / p99 / max [ms]"),
                  f"{t['median']:.3f} / {t['p99']:.3f} / {t['max']:.3f}")
    w = r["planner_wait_ms"]
    table.add_row(escape("waiting on the planner [ms]"),
                  f"{w['total']:.0f} ({w['per_tick']:.3f} per tick)")
    table.add_row(escape("loop / log / physics [s]"),
                  f"{r['loop_s']} / {r['log_s']} / {r['physics_s']}")
    _out.print(table)
    if args.json:
        Path(args.json).write_text(json.dumps(r, indent=2) + "\n")
    return EXIT_OK


def _bench_soak(args: argparse.Namespace) -> int:
    from pushsim.sim.experiments.soak import SHORT, soak

    spans = SHORT if args.short else (600.0, 300.0, 60.0, 60.0)

    def progress(name, sc) -> None:
        _err.print(f"bench soak: {name}, {sc.duration:g} s simulated, {len(sc.push)} pushes "
                   "...")

    r = soak(*spans, out=Path(args.out) if args.out else None, progress=progress)
    table = Table(title=f"soak: the first against the last {r['minute_s']:g} s simulated")
    for col in ("run", "fell", "peak RSS run / planner [MB] (vs baseline)",
                "RSS first / last [MB] (the records' growth)",
                "tick p99 first / last [ms]", "foothold creep x [mm] (per step)"):
        table.add_column(escape(col))
    for name, x in r["runs"].items():
        table.add_row(
            f"{name} ({x['sim_time_s']:g} s)", "[red]fell[/red]" if x["fell"] else "no",
            " / ".join(f"{x['peak_rss_mb'][k]:.0f}" + (
                f" ({x['peak_rss_vs_baseline'][k]:.2f}x)" if "peak_rss_vs_baseline" in x else "")
                for k in ("run", "planner")),
            f"{x['rss_mb']['first_minute_max']:.0f} / {x['rss_mb']['last_minute_max']:.0f} "
            f"(+{x['records_growth_mb']:.0f})",
            f"{x['tick_p99_ms']['first_minute']:.2f} / {x['tick_p99_ms']['last_minute']:.2f}",
            f"{x['foothold_creep_mm']['x']:.1f} ({x['foothold_creep_mm']['per_step_x']:.3f})"
            if name != "mixed" else "-")
    _out.print(table)
    if args.json:
        Path(args.json).write_text(json.dumps(r, indent=2) + "\n")
    return EXIT_EXPECTATION if any(x["fell"] for x in r["runs"].values()) else EXIT_OK


def cmd_report(args: argparse.Namespace) -> int:
    """Figures like the paper's Fig. 7-9 from a finished run's folder."""
    from pydantic import ValidationError

    from pushsim.sim.outputs.figures import write_figures
    from pushsim.sim.outputs.records import SavedTrace
    from pushsim.sim.scenario import Scenario

    run = Path(args.run_dir)
    needed = [run / "trace.npz", run / "scenario.json", run / "summary.json"]
    missing = [str(p) for p in needed if not p.is_file()]
    if missing:
        raise BadInput([f"{p}: missing (a run folder written by `pushsim run`)" for p in missing])
    try:
        scenario = Scenario.model_validate_json((run / "scenario.json").read_text())
    except ValidationError as exc:
        raise BadInput([f"{run / 'scenario.json'}: not a scenario: {exc.errors()[0]['msg']}"]
                       ) from None
    model = json.loads((run / "summary.json").read_text()).get("model", "?")
    trace = SavedTrace(run / "trace.npz")
    out = Path(args.out) if args.out else run / "figures"
    paths = write_figures(trace, scenario, out, model, trace.measured)
    for p in paths:
        _out.print(f"wrote {p}")
    return EXIT_OK


def cmd_view(args: argparse.Namespace) -> int:
    """Open the Rerun viewer on a run folder's run.rrd, or serve the web viewer (--web)."""
    import shutil
    import subprocess

    path = Path(args.run_dir)
    rrd = path / "run.rrd" if path.is_dir() else path
    if not rrd.is_file():
        raise BadInput([f"{rrd}: no such file (runs write run.rrd unless --no-log)"])
    if args.web:
        return _serve_web(rrd, args)
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        _err.print(f"no display here: serve the web viewer instead, `pushsim view "
                   f"{args.run_dir} --web`, and open the URL it prints (from another "
                   f"machine: through SSH port forwarding, see `pushsim view --help`)")
        return EXIT_NOT_HERE
    exe = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
    return subprocess.call([exe, str(rrd)])


def _port(text: str) -> int:
    """A TCP port for argparse: 0 (a free one) to 65535."""
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a port number, not {text!r}") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"a port is 0 to 65535, not {port}")
    return port


def _serve_web(rrd: Path, args: argparse.Namespace) -> int:
    """``pushsim view --web``: serve until Ctrl-C (pushsim.sim.outputs.webview)."""
    from pushsim.sim.outputs.webview import ServeError, WebViewer

    try:
        viewer = WebViewer(rrd, args.port, args.grpc_port, args.bind)
        viewer.start()
    except ServeError as exc:
        raise BadInput([f"view --web: {exc}"]) from None
    _out.print(f"serving {rrd} (Rerun web viewer, port {viewer.web_port}; recording, "
               f"port {viewer.grpc_port})")
    _out.print(f"open {viewer.url}", soft_wrap=True, markup=False)
    if args.bind in ("127.0.0.1", "localhost", "::1"):
        _out.print(f"from another machine: ssh -L {viewer.web_port}:localhost:"
                   f"{viewer.web_port} -L {viewer.grpc_port}:localhost:{viewer.grpc_port} "
                   f"THIS_HOST, then open the same URL there", soft_wrap=True, markup=False)
    _out.print("Ctrl-C stops", markup=False)
    try:
        code = viewer.wait()
    except KeyboardInterrupt:
        code = None
    finally:
        viewer.stop()
    if code is not None:  # it stopped by itself
        _err.print(f"the viewer's server exited with code {code}:\n{viewer.output()}",
                   markup=False)
        return EXIT_NOT_HERE
    _out.print("stopped")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    """The argparse tree of every subcommand."""
    parser = argparse.ArgumentParser(
        prog="pushsim",
        description="Humanoid push recovery: simultaneous ZMP/footstep optimization on the "
        "analytical DCM (Kamioka et al. 2018), E2-DR-class robot in MuJoCo.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("check", help="validate scenario files")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("model-info", help="DoF, mass, height, CoM, sensors, actuators")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_model_info)

    p = sub.add_parser("scenarios", help="list the built-in scenarios")
    p.set_defaults(func=cmd_scenarios)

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
                   "timing plus crossover steps (beyond the paper); "
                   "[expect] is then not checked")
    p.add_argument("--planner", choices=("lockstep", "realtime", "inprocess"),
                   default="lockstep", help="planner process mode (mujoco model; default "
                   "lockstep: deterministic)")
    p.add_argument("--video", action="store_true",
                   help="also write run.mp4 (headless, MuJoCo's renderer) and add it to run.rrd")
    _robot_option(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("render", help="write run.mp4 of a finished whole-body run")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.add_argument("--still", type=float, default=None, metavar="T",
                   help="only the frame at simulated time T [s], as RUN_DIR/frame_<T>.png")
    p.set_defaults(func=cmd_render)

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
    _robot_option(p)
    p.set_defaults(func=cmd_ablate)

    p = sub.add_parser("report", help="figures like the paper's Fig. 7-9 from a run folder")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.add_argument("--out", metavar="DIR", help="where to write (default RUN_DIR/figures)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser(
        "view", help="open the Rerun viewer on a run (--web: in a browser, no display needed)",
        description="Open the Rerun viewer on a run folder's run.rrd. Without a display "
        "(a remote machine, a container, a cluster node), --web serves the Rerun web "
        "viewer from here and prints the URL to open; from another machine, forward both "
        "ports through SSH (ssh -L 9090:localhost:9090 -L 9876:localhost:9876 HOST) and "
        "open the same URL, or listen on every interface with --bind 0.0.0.0 on a network "
        "you trust. Ctrl-C stops it.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run folder, or its run.rrd")
    p.add_argument("--web", action="store_true",
                   help="serve the web viewer instead of opening the native one")
    p.add_argument("--port", type=_port, default=9090, metavar="PORT",
                   help="--web: HTTP port of the viewer page (default 9090; 0: a free one)")
    p.add_argument("--grpc-port", type=_port, default=9876, metavar="PORT",
                   help="--web: port the recording streams from (default 9876; 0: a free "
                   "one)")
    p.add_argument("--bind", default="127.0.0.1", metavar="ADDRESS",
                   help="--web: address to listen on (default 127.0.0.1, this machine "
                   "only; 0.0.0.0: every interface)")
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("capability", help="bisect the largest survivable push at the start "
                       "of single support")
    p.add_argument("--model", choices=("mujoco", "lip"), default="lip")
    p.add_argument("--no-footsteps", action="store_true",
                   help="ZMP re-planning only (same as --strategy zmp)")
    p.add_argument("--strategy", choices=STRATEGIES, default="full",
                   help="full (the paper), zmp (footstep optimization off), stabilizer "
                   "(no re-planning), hip (full plus the upper body's angular momentum), "
                   "timing (hip plus step timing) or timing+crossover (timing plus "
                   "crossover steps)")
    p.add_argument("--direction", default="forward",
                   help="push direction: forward, backward, left, right (world axes; the "
                   "push comes while the left foot swings) or x,y,z (write --direction=-1,0,0 "
                   "for a vector starting with a minus)")
    p.add_argument("--tol", type=float, default=0.5, help="bracket width [N*s]")
    p.add_argument("--regimes", action="store_true",
                   help="bisect the response thresholds (none/zmp/footstep) instead")
    p.add_argument("--peak", type=float, default=None, metavar="N",
                   help="half-sine pushes with this peak force [N], as long as the impulse "
                   "needs (rigid-bar pushes); default: 50 ms long")
    p.add_argument("--json", metavar="PATH", help="also write the result as JSON")
    _robot_option(p)
    p.set_defaults(func=cmd_capability)

    p = sub.add_parser("map", help="push-recovery map: capability over direction x gait phase, "
                       "against the LIP bound")
    p.add_argument("scenario", nargs="?", metavar="SCENARIO",
                   help="its gait (default walk_in_place; e.g. walk_forward for 0.3 m/s)")
    p.add_argument("--model", choices=("lip", "mujoco"), default="lip")
    p.add_argument("--strategy", choices=STRATEGIES, default="full")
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
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="workers (default: one per core)")
    p.add_argument("--backend", choices=("local", "ray"), default="local")
    p.add_argument("--address", default=None, metavar="ADDR",
                   help="a Ray cluster to join (--backend ray; default: start a local one)")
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
    p.add_argument("--json", metavar="PATH", help="also write the cells as JSON here")
    _robot_option(p)
    p.set_defaults(func=cmd_map)

    p = sub.add_parser("bench", help="benchmarks")
    bench = p.add_subparsers(dest="what", required=True, metavar="WHAT")
    p = bench.add_parser("planner", help="re-plan timing (>= 1000 re-plans, pushes)")
    p.add_argument("--solver", choices=("osqp", "daqp"), default="daqp")
    p.add_argument("--strategy", choices=("full", "timing"), default="full",
                   help="timing: with step timing on; also reports the candidates per re-plan")
    p.add_argument("--json", metavar="PATH", help="also write the result as JSON")
    p.set_defaults(func=cmd_bench)
    p = bench.add_parser("sim", help="the whole-body loop against bare physics (8 steps, log on)")
    p.add_argument("--json", metavar="PATH", help="also write the result as JSON")
    p.set_defaults(func=cmd_bench)
    p = bench.add_parser("soak", help="10 min on the spot, 5 min mixed with pushes: memory, "
                         "tick time, foothold creep (exit 1 on a fall)")
    p.add_argument("--short", action="store_true",
                   help="a minute in all: 30 s on the spot, 30 s mixed, a 15 s baseline (CI)")
    p.add_argument("--out", metavar="DIR", help="keep the three run folders here")
    p.add_argument("--json", metavar="PATH", help="also write the result as JSON")
    p.set_defaults(func=cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pushsim`` console script; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except BadInput as exc:
        for line in exc.messages:
            _err.print(Text.assemble(("error", "bold red"), f": {line}"), soft_wrap=True)
        return EXIT_BAD_INPUT
    except ModelNotFoundError as exc:
        _err.print(Text.assemble(("error", "bold red"), f": {exc}"), soft_wrap=True)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
