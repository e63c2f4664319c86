"""A long run's per-tick records on disk, so that its memory does not grow with its length.

A whole-body run records about 60 numbers per control tick (0.27 MB per simulated
second at 500 Hz): an hour's run would hold a gigabyte. With a folder given,
:class:`Spool` makes each record array a memory map of an unnamed file there (gone
when the last view of it is), and keeps only a block of ``BLOCK`` ticks resident:
as the run enters a block, it writes the block's initial values (NaN, say) and hands
the pages written before back to the file (``madvise(MADV_DONTNEED)``: a shared
file map's pages leave the process's memory, their contents stay in the file).
The arrays are ordinary numpy arrays (views of the maps) to every reader, with the
same bits as in memory; :func:`release` hands back what a reader touched, so that
writing a long run's folder a chunk at a time stays as small as the run
(``pushsim.sim.outputs``).

Without a folder the arrays are plain in-memory arrays, filled at once, and
:meth:`Spool.advance` and :func:`release` do nothing.
"""

from __future__ import annotations

import mmap
import tempfile
from pathlib import Path

import numpy as np

BLOCK = 5000  # control ticks resident at a time (10 s at 500 Hz)
PREPARE_ROWS = 1000  # rows of one array a call of Spool.prepare sets


class Spool:
    """Makes a run's per-tick record arrays (module docstring).

    Args:
        folder: Where the files go (a run's own folder: on the disk its outputs go to,
            not a tmpfs in memory); None keeps the records in memory.
    """

    def __init__(self, folder: Path | None = None):
        self.folder = folder
        self._arrays: list[tuple[np.memmap, float]] = []  # (array, its initial value)
        self._ahead = (-1, 0, 0)  # prepare(): (next block's start, array, rows done) set

    @property
    def on_disk(self) -> bool:
        """Whether the records go to files."""
        return self.folder is not None

    def array(self, shape: tuple[int, ...], fill: float = np.nan, dtype=float) -> np.ndarray:
        """A record array of ``shape`` (ticks first) whose every element starts at ``fill``.

        On disk, a block's elements are set as :meth:`advance` enters it.
        """
        if self.folder is None:
            return np.zeros(shape, dtype) if fill == 0 else np.full(shape, fill, dtype)
        self.folder.mkdir(parents=True, exist_ok=True)
        size = max(1, int(np.prod(shape))) * np.dtype(dtype).itemsize
        with tempfile.TemporaryFile(dir=self.folder) as f:  # unnamed: the map keeps it
            f.truncate(size)  # sparse: nothing is written until a block is entered
            a = np.memmap(f, dtype, "r+", shape=shape) if np.prod(shape) else \
                np.zeros(shape, dtype)
        if isinstance(a, np.memmap):
            self._arrays.append((a, fill))
            # a plain ndarray view: indexing a memmap makes a memmap of each element or
            # row (292517 in walk_in_place's records, 16 a control tick)
            return a.view(np.ndarray)
        return a

    def advance(self, k: int) -> None:
        """Tick ``k`` is next: on entering a block, set it and hand back the pages before.

        What :meth:`prepare` has set of the block ahead of it is not set again.
        """
        if k % BLOCK or not self._arrays:
            return
        self.release()
        start, done, rows = self._ahead
        for j, (a, fill) in enumerate(self._arrays):
            if start != k or j > done:
                a[k:k + BLOCK] = fill
            elif j == done:
                a[k + rows:k + BLOCK] = fill
        self._ahead = (-1, 0, 0)

    def prepare(self, k: int) -> bool:
        """Set a slice of the next block's initial values ahead of it (tick ``k`` is next).

        For a loop with time to spare between its ticks (realtime): entering a block
        otherwise sets every array's next 10 s at once, writing pages the file system
        has to find room for (2.4 MB), which stalled realtime runs for 8-21 ms. Each
        call sets ``PREPARE_ROWS`` rows of one array; False when the next block is set
        (or there is none: in memory, or the last block).
        """
        if not self._arrays:
            return False
        start = (k // BLOCK + 1) * BLOCK
        if self._ahead[0] != start:
            self._ahead = (start, 0, 0)
        _s, j, rows = self._ahead
        while j < len(self._arrays):
            a, fill = self._arrays[j]
            if start + rows < min(len(a), start + BLOCK):
                a[start + rows:start + min(rows + PREPARE_ROWS, BLOCK)] = fill
                self._ahead = (start, j, rows + PREPARE_ROWS)
                return True
            j, rows = j + 1, 0
            self._ahead = (start, j, 0)
        return False

    def release(self) -> None:
        """Hand every record array's resident pages back to its file."""
        release(*(a for a, _ in self._arrays))


def release(*arrays) -> None:
    """Hand back the resident pages of arrays that map a file (any view of one); others: no-op.

    The contents stay: a later read brings them back from the file.
    """
    seen: set[int] = set()
    for a in arrays:
        m = a
        while m is not None and not isinstance(m, mmap.mmap):  # the view's map, if any
            m = getattr(m, "_mmap", None) or getattr(m, "base", None)
        if m is not None and id(m) not in seen and not m.closed:
            seen.add(id(m))
            m.madvise(mmap.MADV_DONTNEED)
