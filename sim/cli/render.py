"""``pushsim render RUN_DIR``: run.mp4 of a finished whole-body run."""

from __future__ import annotations

import argparse
import math
import zipfile
from pathlib import Path

from rich.text import Text

from pushsim.sim.cli.common import (
    EXIT_NOT_HERE,
    EXIT_OK,
    BadInput,
    console,
    err,
)
from pushsim.sim.outputs.folder import incomplete


def render_video(run_dir: Path, still: float | None = None) -> int:
    """Render run.mp4 (and add it to run.rrd), or one still; 0, or EXIT_NOT_HERE without GL."""
    from pushsim.sim.outputs.video import VideoUnavailable, add_to_rrd, render_run

    try:
        path = render_run(run_dir, progress=True, still=still)
    except VideoUnavailable as exc:
        err.print(Text.assemble(("no video", "bold red"), f": {exc}"), soft_wrap=True)
        return EXIT_NOT_HERE
    console.print(f"wrote {path}")
    rrd = run_dir / "run.rrd"
    if still is None and rrd.is_file():
        add_to_rrd(rrd, path, run_dir)
        console.print(f"added it to {rrd} (entity /video)")
    return EXIT_OK


def cmd_render(args: argparse.Namespace) -> int:
    """run.mp4 of a finished whole-body run, from its trace.npz (and into its run.rrd)."""
    if args.still is not None and not (math.isfinite(args.still) and args.still >= 0.0):
        raise BadInput([f"--still: a simulated time >= 0 [s] (got {args.still:g})"])
    run_dir = Path(args.run_dir)
    if incomplete(run_dir):
        raise BadInput([f"{run_dir}: an incomplete run (run.incomplete: interrupted, "
                        "failed or still running); run the scenario again"])
    missing = [n for n in ("trace.npz", "scenario.json") if not (run_dir / n).is_file()]
    if missing:
        raise BadInput([f"{run_dir}: not a run folder (no {', '.join(missing)}; `pushsim run` "
                        "writes them)"])
    from pushsim.sim.outputs.video import check_renderable

    try:
        problem = check_renderable(run_dir)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise BadInput([f"{run_dir}: damaged ({exc}); run the scenario again"]) from None
    if problem is not None:
        raise BadInput([f"{run_dir}: {problem}"])
    return render_video(run_dir, args.still)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``render`` subcommand's options."""
    p = sub.add_parser("render", help="write run.mp4 of a finished whole-body run")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run folder written by `pushsim run`")
    p.add_argument("--still", type=float, default=None, metavar="T",
                   help="only the frame at simulated time T [s], as RUN_DIR/frame_<T>.png")
    p.set_defaults(func=cmd_render)
