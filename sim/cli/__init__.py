"""The ``pushsim`` command line: one module per subcommand, each with its options.

Each module ``pushsim.sim.cli.<name>`` has ``add_parser(sub)`` (its options) and
``cmd_<name>(args)`` (what it does, returning an exit code,
:mod:`pushsim.sim.cli.common`).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from collections.abc import Sequence

from rich.text import Text

from pushsim.sim.cli import (
    ablate,
    bench,
    capability,
    check,
    model_info,
    params,
    protocol,
    render,
    report,
    run,
    scenarios,
    view,
)
from pushsim.sim.cli import map as map_cmd
from pushsim.sim.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_BROKEN_PIPE,
    EXIT_BUG,
    EXIT_INTERRUPTED,
    EXIT_TERMINATED,
    BadInput,
    Terminated,
    err,
)
from pushsim.sim.robot.model import ModelNotFoundError

# the order `pushsim --help` lists them in
SUBCOMMANDS = (check, model_info, scenarios, params, run, render, ablate, report, view,
               capability, map_cmd, protocol, bench)


def build_parser() -> argparse.ArgumentParser:
    """The argparse tree of every subcommand."""
    parser = argparse.ArgumentParser(
        prog="pushsim",
        description="Humanoid push recovery: simultaneous ZMP/footstep optimization on the "
        "analytical DCM (Kamioka et al. 2018), E2-DR-class robot in MuJoCo.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in SUBCOMMANDS:
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pushsim`` console script; returns the exit code."""
    args = build_parser().parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _terminate) \
        if threading.current_thread() is threading.main_thread() else None
    try:
        return int(args.func(args))
    except (KeyboardInterrupt, Terminated) as exc:  # a subcommand that keeps nothing
        err.print("interrupted; nothing kept" if isinstance(exc, KeyboardInterrupt)
                  else "terminated; nothing kept")
        return EXIT_INTERRUPTED if isinstance(exc, KeyboardInterrupt) else EXIT_TERMINATED
    except (BadInput, ModelNotFoundError) as exc:
        for line in exc.messages if isinstance(exc, BadInput) else [str(exc)]:
            err.print(Text.assemble(("error", "bold red"), f": {line}"), soft_wrap=True)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # the reader left (``pushsim scenarios | head``): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except Exception as exc:
        if os.environ.get("PUSHSIM_TRACEBACK"):
            raise
        return _bug_report(exc, argv)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _bug_report(exc: Exception, argv: Sequence[str] | None) -> int:
    """An exception no subcommand expected: one line to the user, the traceback to a file.

    Every refusal of input is a :class:`BadInput` (exit 2), so anything else reaching
    here is a bug in pushsim (:mod:`pushsim.sim.outputs.bugreport`); set
    ``PUSHSIM_TRACEBACK=1`` to have it raised instead.
    """
    from pushsim.sim.outputs.bugreport import save

    path = save(exc, f"command: pushsim {' '.join(sys.argv[1:] if argv is None else argv)}")
    err.print(Text.assemble(("error", "bold red"),
                            f": a bug in pushsim ({type(exc).__name__}: {exc}); please report "
                            f"it with {path}, which holds the traceback"), soft_wrap=True)
    return EXIT_BUG


def _terminate(signum: int, frame: object) -> None:
    """SIGTERM: unwind like Ctrl-C, so that the run's planner and folder are closed."""
    raise Terminated


if __name__ == "__main__":
    sys.exit(main())
