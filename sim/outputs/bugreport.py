"""A bug's traceback, saved for a report instead of shown: what the user sees is one line.

Every refusal of input is a clean message (exit 2); an exception nobody expected is a
bug in pushsim. The CLI (:func:`pushsim.sim.cli.main`) and the planner process save its
traceback here, with the command and the versions, and print the file's path.
"""

from __future__ import annotations

import os
import platform
import sys
import tempfile
import traceback
from pathlib import Path


def save(exc: BaseException, where: str) -> Path:
    """Write ``exc``'s traceback, ``where`` it happened and the versions to a new file.

    The file is in the temporary folder, named ``pushsim-bug-*.txt``; returns its path.
    """
    from pushsim import __version__

    fd, path = tempfile.mkstemp(prefix="pushsim-bug-", suffix=".txt")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(f"pushsim {__version__}, Python {platform.python_version()}, "
                f"{platform.platform()}\n")
        f.write(f"{where}\ncommand line: {' '.join(sys.argv)}\n\n")
        f.write("".join(traceback.format_exception(exc)))
    return Path(path)
