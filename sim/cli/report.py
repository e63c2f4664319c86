"""``pushsim report RUN_DIR``: figures like the paper's Fig. 7-9 from a run folder."""

from __future__ import annotations

import argparse
import json
import zipfile
from pathlib import Path

from pushsim.sim.cli.common import (
    EXIT_OK,
    BadInput,
    console,
)
from pushsim.sim.outputs.folder import incomplete


def cmd_report(args: argparse.Namespace) -> int:
    """Figures like the paper's Fig. 7-9 from a finished run's folder."""
    from pydantic import ValidationError

    from pushsim.sim.config.scenario import Scenario
    from pushsim.sim.outputs.figures import write_figures
    from pushsim.sim.outputs.records import SavedTrace

    run = Path(args.run_dir)
    if incomplete(run):
        raise BadInput([f"{run}: an incomplete run (run.incomplete: interrupted, "
                        "failed or still running); run the scenario again"])
    needed = [run / "trace.npz", run / "scenario.json", run / "summary.json"]
    missing = [str(p) for p in needed if not p.is_file()]
    if missing:
        raise BadInput([f"{p}: missing (a run folder written by `pushsim run`)" for p in missing])
    try:
        scenario = Scenario.model_validate_json((run / "scenario.json").read_text())
    except ValidationError as exc:
        raise BadInput([f"{run / 'scenario.json'}: not a scenario: {exc.errors()[0]['msg']}"]
                       ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise BadInput([f"{run / 'scenario.json'}: cannot read it ({exc})"]) from None
    try:
        summary = json.loads((run / "summary.json").read_text(encoding="utf-8"))
        model = summary.get("model", "?") if isinstance(summary, dict) else "?"
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BadInput([f"{run / 'summary.json'}: damaged, not JSON ({exc}); run the "
                        "scenario again"]) from None
    try:
        trace = SavedTrace(run / "trace.npz")
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise BadInput([f"{run / 'trace.npz'}: damaged ({exc}); run the scenario "
                        "again"]) from None
    out = Path(args.out) if args.out else run / "figures"
    if out.exists() and not out.is_dir():
        raise BadInput([f"--out {out}: a file is there, not a folder"])
    paths = write_figures(trace, scenario, out, model, trace.measured)
    for p in paths:
        console.print(f"wrote {p}")
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``report`` subcommand's options."""
    p = sub.add_parser("report", help="figures like the paper's Fig. 7-9 from a run folder")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run folder written by `pushsim run`")
    p.add_argument("--out", metavar="DIR", help="where to write (default RUN_DIR/figures)")
    p.set_defaults(func=cmd_report)
