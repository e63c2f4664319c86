"""``pushsim bench planner|sim|soak``: the planner's, the loop's and long runs' timing."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rich.table import Table
from rich.text import Text

from pushsim.sim.cli.common import (
    EXIT_EXPECTATION,
    EXIT_OK,
    console,
    err,
    output_file,
    write_file,
)


def cmd_bench(args: argparse.Namespace) -> int:
    """Planner timing along a walking-in-place LIP run with pushes; or the loop's timing."""
    json_path = output_file(args.json)
    if args.what == "sim":
        return _bench_sim(args, json_path)
    if args.what == "soak":
        return _bench_soak(args, json_path)
    from pushsim.sim.experiments.bench import bench_planner

    result = bench_planner(args.solver, strategy=args.strategy)
    table = Table(title=f"planner benchmark: {result['replans']} re-plans, {result['solver']}, "
                  f"strategy {result['strategy']}, {result['cpu']}")
    for col in ("", "median [ms]", "p99 [ms]", "max [ms]"):
        table.add_column(col)  # a unit in brackets is rich markup otherwise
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
    console.print(table)
    if result["strategy"] == "timing":
        c = result["candidates"]
        console.print(f"re-timed clocks tried per re-plan: mean {c['mean']:.2f}, max {c['max']}; "
                      f"{result['searched']} re-plans searched, {result['retimed_steps']} steps "
                      f"re-timed")
    console.print(f"walking: {walking['replans']} of the re-plans, at {walking['speed']:g} m/s "
                  f"with pushes of {', '.join(f'{j:g}' for j in walking['impulses'])} N·s, "
                  f"{walking['failures']} not solved strictly")
    it = result["iterations"]
    console.print(f"iterations (all solves of a re-plan) median {it['median']}, p99 {it['p99']}, "
                  f"max {it['max']}; failures {result['failures']} (relaxed {result['relaxed']}, "
                  f"kept previous {result['kept_previous']}); re-plans with a solve at its "
                  f"iteration limit {result['capped']}")
    if json_path is not None:
        write_file(json_path, json.dumps(result, indent=2) + "\n")
    return EXIT_OK


def _bench_sim(args: argparse.Namespace, json_path: Path | None) -> int:
    from pushsim.sim.experiments.bench import SIM_PUSH, SIM_STEPS, WALK_SPEED, bench_sim

    console.print(f"bench sim: bare physics, then {SIM_STEPS} steps forward at {WALK_SPEED:g} m/s "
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
    table.add_row("control tick median / p99 / max [ms]",
                  f"{t['median']:.3f} / {t['p99']:.3f} / {t['max']:.3f}")
    w = r["planner_wait_ms"]
    table.add_row("waiting on the planner [ms]",
                  f"{w['total']:.0f} ({w['per_tick']:.3f} per tick)")
    table.add_row("loop / log / physics [s]",
                  f"{r['loop_s']} / {r['log_s']} / {r['physics_s']}")
    console.print(table)
    if json_path is not None:
        write_file(json_path, json.dumps(r, indent=2) + "\n")
    return EXIT_OK


def _bench_soak(args: argparse.Namespace, json_path: Path | None) -> int:
    from pushsim.sim.experiments.soak import SHORT, soak

    spans = SHORT if args.short else (600.0, 300.0, 60.0, 60.0)

    def progress(name, sc) -> None:
        err.print(f"bench soak: {name}, {sc.duration:g} s simulated, {len(sc.push)} pushes "
                  "...")

    r = soak(*spans, out=Path(args.out) if args.out else None, progress=progress)
    table = Table(title=f"soak: the first against the last {r['minute_s']:g} s simulated")
    for col in ("run", "fell", "peak RSS run / planner [MB] (vs baseline)",
                "RSS first / last [MB] (the records' growth)",
                "tick p99 first / last [ms]", "foothold creep x [mm] (per step)"):
        table.add_column(col)
    for name, x in r["runs"].items():
        table.add_row(
            f"{name} ({x['sim_time_s']:g} s)", Text("fell", "red") if x["fell"] else "no",
            " / ".join(f"{x['peak_rss_mb'][k]:.0f}" + (
                f" ({x['peak_rss_vs_baseline'][k]:.2f}x)" if "peak_rss_vs_baseline" in x else "")
                for k in ("run", "planner")),
            f"{x['rss_mb']['first_minute_max']:.0f} / {x['rss_mb']['last_minute_max']:.0f} "
            f"(+{x['records_growth_mb']:.0f})",
            f"{x['tick_p99_ms']['first_minute']:.2f} / {x['tick_p99_ms']['last_minute']:.2f}",
            f"{x['foothold_creep_mm']['x']:.1f} ({x['foothold_creep_mm']['per_step_x']:.3f})"
            if name != "mixed" else "-")
    console.print(table)
    if json_path is not None:
        write_file(json_path, json.dumps(r, indent=2) + "\n")
    return EXIT_EXPECTATION if any(x["fell"] for x in r["runs"].values()) else EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``bench`` subcommand's options."""
    p = sub.add_parser("bench", help="benchmarks")
    bench = p.add_subparsers(dest="what", required=True, metavar="WHAT")
    p = bench.add_parser("planner", help="re-plan timing (>= 1000 re-plans, pushes)")
    p.add_argument("--solver", choices=("osqp", "daqp"), default="daqp",
                   help="the planner's QP solver")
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
