"""A run folder owned while it is written: locked, marked incomplete, cleared of a past run.

While ``pushsim run`` (or :func:`pushsim.run`) writes a folder it holds ``run.incomplete``
open with an exclusive lock (``flock``): a second run into the same folder finds it locked
and is refused (:class:`FolderBusyError`); the lock goes with the process, however it
ends. The file is removed last, when every output is on disk, so a folder that still has
it is not a finished run (interrupted, killed, or still running), and ``report``,
``render`` and ``view`` refuse it. At the start the outputs of a run before are removed,
so that nothing stale is left beside the new run's files.

A map's folder is owned the same way (``map.incomplete``; its outputs map.json, map.csv
and the figures), while its cell cache ``cells/`` is kept: an interrupted map resumes from it;
so are an ablation's (``ablation.incomplete``) and a protocol's (``protocol.incomplete``).
"""

from __future__ import annotations

import fcntl
import os
import shutil
from pathlib import Path
from typing import IO

MARKER = "run.incomplete"
# what a run writes (pushsim.sim.outputs.write, .video); nothing else in the folder is touched
OUTPUTS = ("summary.json", "figures", "trace.npz", "scenario.json", "run.rrd", "run.mp4")
MAP_MARKER = "map.incomplete"
MAP_OUTPUTS = ("map.json", "map.csv", "map*.png")  # pushsim.sim.experiments.pushmap.write_map
ABLATION_MARKER = "ablation.incomplete"
ABLATION_OUTPUTS = ("ablation.json", "ablation.png")  # pushsim.sim.cli.ablate
PROTOCOL_MARKER = "protocol.incomplete"
PROTOCOL_OUTPUTS = ("protocol.json", "protocol.png", "scenarios")  # pushsim.sim.cli.protocol


class FolderBusyError(RuntimeError):
    """Another run is writing this folder now."""


class RunFolder:
    """The folder of one run, owned from :meth:`open` until :meth:`finish`."""

    def __init__(self, path: Path, marker: str = MARKER, outputs: tuple[str, ...] = OUTPUTS,
                 what: str = "pushsim run"):
        """A folder to own.

        ``path``: the folder (made if missing); ``marker``: the marker file's name;
        ``outputs``: the names (glob patterns) of what is written there; ``what``: the
        writer, as the marker names it.
        """
        self.path = path
        self.marker = marker
        self.outputs = outputs
        self.what = what
        self._lock: IO[str] | None = None

    def open(self) -> None:
        """Lock the folder, mark it incomplete and clear a past run's outputs.

        Raises:
            FolderBusyError: Another run holds the folder.
            OSError: The folder cannot be made or written.
        """
        self.path.mkdir(parents=True, exist_ok=True)
        lock = open(self.path / self.marker, "a+", encoding="utf-8")  # noqa: SIM115 (held open)
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.seek(0)
            holder = lock.read().strip()
            lock.close()
            raise FolderBusyError(f"{self.path}: another run is writing it ({holder or 'a run'});"
                                  " wait for it, or give another --out") from None
        lock.seek(0)
        lock.truncate()
        lock.write(f"{self.what}, pid {os.getpid()}: not finished\n")
        lock.flush()
        self._lock = lock
        for pattern in self.outputs:
            for old in self.path.glob(pattern):
                if old.is_dir() and not old.is_symlink():
                    shutil.rmtree(old)
                elif old.exists() or old.is_symlink():
                    old.unlink()

    def finish(self) -> None:
        """Every output is written: remove the marker, then let the lock go."""
        (self.path / self.marker).unlink(missing_ok=True)
        self.release()

    def release(self) -> None:
        """Let the lock go, leaving the marker (the run did not finish)."""
        if self._lock is not None:
            self._lock.close()
            self._lock = None


def incomplete(path: Path) -> bool:
    """Whether ``path`` holds a run that has not finished (its marker is there)."""
    return (path / MARKER).exists()
