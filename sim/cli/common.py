"""What every subcommand shares: exit codes, consoles, bad input, common options, progress.

Exit codes: 0 ran and every ``[expect]`` entry held; 1 ran but an expectation failed;
2 bad input (the message names file, field and problem; no traceback; nothing
written); 3 not possible on this machine (``view`` without a display, ``--video`` or
``render`` without a GL backend; results written first); 130 / 143 interrupted by
SIGINT / SIGTERM (one line says what was kept); 70 a bug (one line names the file that
holds its traceback, :func:`pushsim.sim.cli.main`).
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console

from pushsim.sim.config.scenario import Scenario, ScenarioError, load_scenario

if TYPE_CHECKING:
    from pushsim.sim.outputs.folder import RunFolder

EXIT_OK, EXIT_EXPECTATION, EXIT_BAD_INPUT, EXIT_NOT_HERE = 0, 1, 2, 3
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143  # SIGINT (Ctrl-C), SIGTERM: 128 + the signal
EXIT_BROKEN_PIPE = 141  # the output's reader left: 128 + SIGPIPE, as a shell reports it
EXIT_BUG = 70  # EX_SOFTWARE (sysexits.h): an error pushsim did not expect, a bug


class Terminated(BaseException):
    """Raised in the main thread on SIGTERM (:func:`pushsim.sim.cli.main` installs it)."""

# No markup: paths, scenario names and messages are printed as they are ("[" included);
# colour goes through rich.text.Text. Soft wrap: a line is not broken into the terminal's
# width (a path stays whole, to copy); tables still fit it.
class _Console(Console):
    """A console whose reader leaving (a broken pipe) is :func:`pushsim.sim.cli.main`'s to end."""

    def on_broken_pipe(self) -> None:
        """Hand the broken pipe on (rich's default ends the process with exit 1, silently)."""
        self.quiet = True
        raise BrokenPipeError


err = _Console(stderr=True, highlight=False, markup=False, soft_wrap=True)
console = _Console(highlight=False, markup=False, soft_wrap=True)


class BadInput(Exception):
    """Raised by a subcommand for input it refuses; printed without traceback, exit 2."""

    def __init__(self, messages: Sequence[str]):
        super().__init__("\n".join(messages))
        self.messages = list(messages)


def output_file(value: str | None, option: str = "--json") -> Path | None:
    """The file ``option`` names, checked before any work is done (None: not given).

    Raises:
        BadInput: It names a folder, a folder that is missing, or one not writable here.
    """
    if value is None:
        return None
    path = Path(value)
    try:
        if path.is_dir():
            raise BadInput([f"{option} {value}: is a folder; give a file's name"])
        folder = path.parent
        if not folder.is_dir():
            raise BadInput([f"{option} {value}: no folder {folder}"])
        if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
            raise BadInput([f"{option} {value}: not writable here"])
    except OSError as e:
        raise BadInput([f"{option} {value}: {e.strerror}"]) from None
    return path


def parallel_options(p: argparse.ArgumentParser, what: str) -> None:
    """``--jobs``, ``--backend local|ray`` and ``--address``: where ``what`` (e.g. "cells") run."""
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help=f"{what} in parallel (default: one per core)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help=f"where the {what} run: a local process pool, or a Ray cluster "
                        "(pushsim[cluster])")
    p.add_argument("--address", default=None, metavar="ADDR",
                   help="a Ray cluster to join (--backend ray; default: start a local one)")


def parallel_problems(args: argparse.Namespace) -> list[str]:
    """What is wrong with :func:`parallel_options`' values (empty: nothing)."""
    problems = []
    if args.jobs is not None and args.jobs < 1:
        problems.append(f"--jobs: must be >= 1 (got {args.jobs})")
    if args.address and args.backend != "ray":
        problems.append("--address: only with --backend ray")
    return problems


def reach_backend(args: argparse.Namespace, jobs: int) -> None:
    """With ``--backend ray``, join or start the cluster now, before anything is written.

    Raises:
        BadInput: Ray is not installed, or ``--address`` cannot be reached.
    """
    if args.backend != "ray":
        return
    from pushsim.sim.experiments.backends import BackendError, connect_ray

    try:
        connect_ray(args.address, jobs)
    except BackendError as exc:
        raise BadInput([str(exc)]) from None


def own_folder(out: Path, marker: str, outputs: tuple[str, ...], what: str) -> RunFolder:
    """The output folder ``out``, owned (:class:`pushsim.sim.outputs.folder.RunFolder`).

    Raises:
        BadInput: Another run is writing it, or it cannot be made.
    """
    from pushsim.sim.outputs.folder import FolderBusyError, RunFolder

    folder = RunFolder(out, marker, outputs, what)
    try:
        folder.open()
    except FolderBusyError as exc:
        raise BadInput([str(exc)]) from None
    except OSError as e:
        raise BadInput([f"--out {out}: cannot make the folder ({e.strerror})"]) from None
    return folder


def write_file(path: Path, text: str) -> None:
    """Write ``path`` whole or not at all: a temporary sibling, renamed into place."""
    part = path.with_name(f".{path.name}.part")
    try:
        part.write_text(text, encoding="utf-8")
        part.replace(path)
    finally:
        part.unlink(missing_ok=True)


def load(path: str | Path) -> Scenario:
    """The scenario at path (a file or a built-in name); BadInput naming the field if not."""
    try:
        return load_scenario(path)
    except ScenarioError as exc:
        raise BadInput(exc.messages) from None


def with_robot(scenario: Scenario, preset: str | None) -> Scenario:
    """The scenario with ``--robot``'s preset in force (None: its own [robot] preset).

    The scenario's explicit [robot] and [sensors] fields still override the preset.
    """
    if preset is None or preset == scenario.robot.preset:
        return scenario
    return scenario.replace(robot={**scenario.robot.model_dump(), "preset": preset})


def note_realism_on_lip(scenario: Scenario, model: str) -> None:
    """Say so when realism settings meet the two-LIP model, which has none of it."""
    from pushsim.sim.robot.realism import Realism, realism_of

    if model == "lip" and realism_of(scenario) != Realism():
        err.print("note: the two-LIP model has no sensors, links or floor: [robot], "
                  "[sensors] and [world] apply to the whole-body robot only")


def robot_option(p: argparse.ArgumentParser) -> None:
    """The ``--robot ideal|realistic`` option."""
    p.add_argument("--robot", choices=("ideal", "realistic"), default=None,
                   help="the robot preset: ideal sensors and model, or realistic noise, "
                        "latency and mass errors (default: the scenario's [robot] preset; "
                        "ideal for capability)")


NAMED_DIRECTIONS = {"forward": (1.0, 0.0, 0.0), "backward": (-1.0, 0.0, 0.0),
                    "left": (0.0, 1.0, 0.0), "right": (0.0, -1.0, 0.0)}


def parse_direction(text: str) -> tuple[float, float, float]:
    """``--direction``: a named direction or x,y,z, returned as a unit vector."""
    if text in NAMED_DIRECTIONS:
        return NAMED_DIRECTIONS[text]
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        v = ()
    if len(v) != 3 or not any(v) or not all(math.isfinite(c) for c in v):
        raise BadInput([f"--direction: give three finite numbers x,y,z, not all zero, or one of "
                        f"{', '.join(NAMED_DIRECTIONS)} (got {text!r})"])
    n = math.sqrt(sum(c * c for c in v))
    if not math.isfinite(n):  # squares past 1e308
        n = math.hypot(*v)
    return (v[0] / n, v[1] / n, v[2] / n)


def bounded(option: str, value: float | None, low: float, high: float, unit: str,
            why: str) -> None:
    """Refuse an option's number unless finite and in [low, high], saying why the bound."""
    if value is not None and not (math.isfinite(value) and low <= value <= high):
        raise BadInput([f"{option}: must be a finite number in [{low:g}, {high:g}] {unit} "
                        f"(got {value:.3g}): {why}"])


# The bisections' bracket width: finer than 0.01 N*s (0.1 mm/s of the robot's speed)
# nothing is learnt, as the verdict flips within it; 50 N*s is most of a map's range.
TOL_BOUNDS = (0.01, 50.0, "[N*s]", "0.01 N*s is 0.1 mm/s of the robot's speed, finer than "
              "any verdict is stable; 50 N*s is most of a map's range")


def port(text: str) -> int:
    """A TCP port for argparse: 0 (a free one) to 65535."""
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a port number, not {text!r}") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"a port is 0 to 65535, not {port}")
    return port


class RunProgress:
    """A rich progress bar over simulated time (plain lines when not on a terminal)."""

    def __init__(self, scenario: Scenario):
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        self._bar = Progress(TextColumn(f"{scenario.name}"), BarColumn(),
                             TextColumn("{task.completed:.1f}/{task.total:.1f} s sim"),
                             TimeRemainingColumn(), console=err, transient=True)
        self._total = scenario.duration
        self.last = 0.0  # [s] the simulated time reached

    def __enter__(self):
        self._bar.__enter__()
        task = self._bar.add_task("run", total=self._total)

        def tick(t: float) -> None:
            self.last = t
            self._bar.update(task, completed=t)

        return tick

    def __exit__(self, *exc):
        return self._bar.__exit__(*exc)


class CellsBar:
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
                             TextColumn("cells"), TimeRemainingColumn(), console=err,
                             transient=True)

    def __enter__(self):
        self._bar.__enter__()
        task = self._bar.add_task("cells", total=None)
        return lambda done, total: self._bar.update(task, completed=done, total=total)

    def __exit__(self, *exc):
        return self._bar.__exit__(*exc)
