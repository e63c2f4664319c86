"""QP solver backends behind one interface (qpsolvers' shape: a Solution that says if it found).

OSQP is the default: set up once per problem structure (one solver kept per structure:
the horizon alternates between a few), then updated (P, A values, q, l, u)
and warm-started; polishing gives the exact active set, so an unused footstep change is
exactly zero. DAQP (a dual active-set solver, installed with mink) is offered for
comparison. The status is read at every solve; a solve that is not "solved" is reported
as not found, with the solver's own status text, for the caller's documented fallback.
"""

from __future__ import annotations

import time
import warnings
from typing import NamedTuple, Protocol

import numpy as np
import osqp
from scipy import sparse

from pushsim.planner.qp import Matrices

MAX_SOLVERS = 600  # OSQP workspaces kept (about 0.2 MB each)


class Solution(NamedTuple):
    """Result of one QP solve."""

    found: bool
    z: np.ndarray | None
    status: str
    iterations: int
    solve_ms: float  # [ms] wall time inside the solver call(s)
    polished: bool = True  # OSQP: the active-set polish succeeded (solution exact, not 1e-4)
    y: np.ndarray | None = None  # dual solution (OSQP), a warm start for the next solve


class Backend(Protocol):
    """A QP solver: ``solve`` never raises on a failed solve, it says so in the Solution."""

    name: str

    def solve(self, mats: Matrices, key: object, pattern: tuple[np.ndarray, np.ndarray],
              x0: np.ndarray | None = None, same_matrices: bool = False,
              y0: np.ndarray | None = None) -> Solution:
        """Solve ``mats``; ``key`` names its structure, ``pattern`` its sparsity, x0 a guess.

        ``same_matrices``: P and A are those of the last solve under ``key``.
        """
        ...


def _csc(dense: np.ndarray, mask: np.ndarray) -> sparse.csc_matrix:
    """CSC matrix holding ``dense`` on ``mask`` (explicit zeros kept, pattern fixed)."""
    rows, cols = np.nonzero(mask.T)  # column-major order: (col, row) pairs
    cols, rows = rows, cols
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=mask.shape[1]))])
    return sparse.csc_matrix((dense[rows, cols], rows, indptr), shape=mask.shape)


def _index(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of the mask's entries in CSC (column-major) order."""
    cols, rows = np.nonzero(mask.T)
    return rows, cols


class OsqpBackend:
    """OSQP with a fixed sparsity pattern per structure, warm-started between re-plans."""

    name = "osqp"

    def __init__(self, eps: float = 1e-3, max_iter: int = 4000, polish: bool = True,
                 refine_eps: float = 1e-4):
        self.eps, self.refine_eps = eps, refine_eps
        self._settings = dict(eps_abs=eps, eps_rel=eps, max_iter=max_iter, polishing=polish,
                              verbose=False, warm_starting=True, adaptive_rho=True,
                              check_termination=5)  # warm-started solves converge in ~15
        self._solvers: dict[object, tuple[object, tuple[np.ndarray, np.ndarray]]] = {}

    def solve(self, mats: Matrices, key: object, pattern: tuple[np.ndarray, np.ndarray],
              x0: np.ndarray | None = None, same_matrices: bool = False,
              y0: np.ndarray | None = None) -> Solution:
        """See :class:`Backend`; ``y0``: duals to start from (rows as in ``mats``)."""
        if key not in self._solvers:
            upper = np.triu(mats.P)  # one solver per structure, kept for its warm start
            solver = osqp.OSQP()
            solver.setup(_csc(upper, pattern[0]), mats.q, _csc(mats.A, pattern[1]),
                         mats.l, mats.u, **self._settings)
            self._solvers[key] = (solver, (_index(pattern[0]), _index(pattern[1])))
        elif same_matrices:  # vectors only: no refactorization
            solver = self._solvers[key][0]
            solver.update(q=mats.q, l=mats.l, u=mats.u)
        else:
            solver, (ip, ia) = self._solvers[key]
            solver.update(q=mats.q, l=mats.l, u=mats.u, Px=np.triu(mats.P)[ip], Ax=mats.A[ia])
        if len(self._solvers) > MAX_SOLVERS:  # least recently set up goes first
            self._solvers.pop(next(iter(self._solvers)))
        if x0 is not None and y0 is not None and len(y0) == len(mats.l):
            solver.warm_start(x=x0, y=y0)
        elif x0 is not None:  # primal guess; the duals stay those of this solver's last solve
            solver.warm_start(x=x0)
        t0 = time.perf_counter()
        res = solver.solve(raise_error=False)
        iters = int(res.info.iter)
        if res.info.status_val == osqp.SolverStatus.OSQP_SOLVED and res.info.status_polish != 1:
            # Polish failed: the answer is only eps-accurate. Finish it at refine_eps,
            # warm-started (rare; keeps constraints exact and unused footsteps at zero).
            solver.update_settings(eps_abs=self.refine_eps, eps_rel=self.refine_eps)
            res = solver.solve(raise_error=False)
            iters += int(res.info.iter)
            solver.update_settings(eps_abs=self.eps, eps_rel=self.eps)
        ms = 1e3 * (time.perf_counter() - t0)
        found = res.info.status_val == osqp.SolverStatus.OSQP_SOLVED
        if not found:
            warnings.warn(f"OSQP did not solve the QP: {res.info.status}", stacklevel=2)
        return Solution(found, np.array(res.x) if found else None, str(res.info.status),
                        iters, ms, int(res.info.status_polish) == 1,
                        np.array(res.y) if found else None)


class DaqpBackend:
    """DAQP on the dense problem (no structure to keep)."""

    name = "daqp"

    def solve(self, mats: Matrices, key: object, pattern: tuple[np.ndarray, np.ndarray],
              x0: np.ndarray | None = None, same_matrices: bool = False,
              y0: np.ndarray | None = None) -> Solution:
        """See :class:`Backend` (DAQP has no structure to keep; key and pattern unused)."""
        from ctypes import c_int

        import daqp

        del key, pattern, x0, same_matrices, y0
        big = 1e20
        lower = np.where(np.isfinite(mats.l), mats.l, -big)
        upper = np.where(np.isfinite(mats.u), mats.u, big)
        sense = np.where(lower == upper, 5, 0).astype(c_int)  # 5: equality (immutable)
        t0 = time.perf_counter()
        x, _, exitflag, info = daqp.solve(mats.P + 1e-9 * np.eye(len(mats.q)), mats.q,
                                          mats.A, upper, lower, sense)
        ms = 1e3 * (time.perf_counter() - t0)
        found = exitflag >= 1
        if not found:
            warnings.warn(f"DAQP did not solve the QP: exit flag {exitflag}", stacklevel=2)
        return Solution(found, np.array(x) if found else None, f"exitflag {exitflag}",
                        int(info.get("iterations", 0)), ms)


def make_backend(name: str) -> Backend:
    """Backend by name: "osqp" (default) or "daqp"."""
    if name == "osqp":
        return OsqpBackend()
    if name == "daqp":
        return DaqpBackend()
    raise ValueError(f"unknown QP solver {name!r} (choose osqp or daqp)")
