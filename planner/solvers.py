"""QP solver backends behind one interface (qpsolvers' shape: a Solution that says if it found).

DAQP (a dual active-set solver) is the default: one workspace per problem structure,
updated and warm-started from its last active set, it solves a re-plan in one iteration
at the median and proves a pushed QP infeasible in a few, and its solution is exact (an
unused footstep change is exactly zero). OSQP (ADMM) is kept for comparison: set up once
per structure, then updated (P, A values, q, l, u) and warm-started; polishing recovers
the exact active set. The status is read at every solve; a solve that is not "solved" is reported
as not found, with the solver's own status text, for the caller's documented fallback.
"""

from __future__ import annotations

import time
import warnings
from typing import NamedTuple, Protocol

import daqp
import numpy as np
import osqp
from scipy import sparse

from pushsim.planner.qp import Matrices

MAX_SOLVERS = 600  # OSQP workspaces kept (about 0.2 MB each)
ITERATION_LIMIT = "iteration limit"  # Solution.status of a solve stopped at its iter_limit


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
    primal_guess: bool  # whether solve uses x0 (else the caller need not compute one)
    needs_pattern: bool  # whether solve reads ``pattern`` (else the caller may pass None)
    relaxed_misses: bool  # the relaxed QP with its miss variables (planner.qp.assemble)

    def solve(self, mats: Matrices, key: object, pattern: tuple[np.ndarray, np.ndarray] | None,
              x0: np.ndarray | None = None, same_matrices: bool = False,
              y0: np.ndarray | None = None, iter_limit: int | None = None) -> Solution:
        """Solve ``mats``; ``key`` names its structure, ``pattern`` its sparsity, x0 a guess.

        ``same_matrices``: P and A are those of the last solve under ``key``.
        ``iter_limit``: stop after this many iterations, not found, with the status
        ITERATION_LIMIT (None: the solver's own; a backend may ignore it).
        """
        ...


def _csc(dense: np.ndarray, mask: np.ndarray) -> sparse.csc_matrix:
    """CSC matrix holding ``dense`` on ``mask`` (explicit zeros kept, pattern fixed)."""
    rows, cols = np.nonzero(mask.T)  # column-major order: (col, row) pairs
    cols, rows = rows, cols
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=mask.shape[1]))])
    return sparse.csc_matrix((dense[rows, cols], rows, indptr), shape=mask.shape)


_Index = tuple[np.ndarray, np.ndarray]  # (rows, cols) of a sparse pattern's nonzeros


def _index(mask: np.ndarray) -> _Index:
    """(rows, cols) of the mask's entries in CSC (column-major) order."""
    cols, rows = np.nonzero(mask.T)
    return rows, cols


class OsqpBackend:
    """OSQP with a fixed sparsity pattern per structure, warm-started between re-plans."""

    name = "osqp"
    primal_guess = True
    needs_pattern = True  # set up once per structure on its fixed sparsity
    relaxed_misses = False  # it does not converge on that form: the penalty in P

    def __init__(self, eps: float = 1e-3, max_iter: int = 4000, polish: bool = True,
                 refine_eps: float = 1e-4):
        self.eps, self.refine_eps = eps, refine_eps
        self._settings = dict(eps_abs=eps, eps_rel=eps, max_iter=max_iter, polishing=polish,
                              verbose=False, warm_starting=True, adaptive_rho=True,
                              check_termination=5)  # warm-started solves converge in ~15
        self._solvers: dict[object, tuple[osqp.OSQP, tuple[_Index, _Index]]] = {}

    def solve(self, mats: Matrices, key: object, pattern: tuple[np.ndarray, np.ndarray] | None,
              x0: np.ndarray | None = None, same_matrices: bool = False,
              y0: np.ndarray | None = None, iter_limit: int | None = None) -> Solution:
        """See :class:`Backend`; ``y0``: duals to start from (rows as in ``mats``).

        ``iter_limit`` is ignored: OSQP keeps its own ``max_iter`` (ADMM iterations are cheap).
        """
        del iter_limit
        assert pattern is not None, "OSQP needs the structure's sparsity pattern"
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
    """DAQP (dual active set) on the dense problem, one workspace per structure, warm-started.

    A structure's workspace is set up once and then updated: DAQP keeps the working set
    of its last solve, so a re-plan 10 ms after the last starts from its active set
    (typically 0-3 iterations). A primal guess is not used: the active set is the better
    start. It detects infeasibility in as many iterations as it solves, where OSQP needs
    hundreds, so a pushed re-plan whose strict QP has no solution costs little.
    """

    name = "daqp"
    primal_guess = False
    needs_pattern = False  # dense
    relaxed_misses = True
    BIG = 1e20  # an infinite bound
    ITER_LIMIT = 10000  # DAQP's own default, when the caller sets none

    def __init__(self) -> None:
        self._models: dict[object, tuple[daqp.Model, np.ndarray]] = {}

    def solve(self, mats: Matrices, key: object, pattern: tuple[np.ndarray, np.ndarray] | None,
              x0: np.ndarray | None = None, same_matrices: bool = False,
              y0: np.ndarray | None = None, iter_limit: int | None = None) -> Solution:
        """See :class:`Backend` (pattern, x0 and y0 unused: the workspace keeps its active set).

        A solve stopped by ``iter_limit`` is not found (DAQP's exit flag -4).
        """
        del pattern, x0, y0
        lower = np.where(np.isfinite(mats.l), mats.l, -self.BIG)
        upper = np.where(np.isfinite(mats.u), mats.u, self.BIG)
        equal = lower == upper
        t0 = time.perf_counter()
        entry = self._models.get(key) if key is not None else None
        if entry is None or not np.array_equal(entry[1], equal):
            model = daqp.Model()
            flag = model.setup(mats.P + 1e-9 * np.eye(len(mats.q)), mats.q, mats.A, upper,
                               lower, np.where(equal, 5, 0).astype(np.intc))
            flag = flag[0] if isinstance(flag, tuple) else flag
            if flag is not None and flag < 0:  # e.g. -5: its Cholesky failed (not convex)
                self._models.pop(key, None)
                ms = 1e3 * (time.perf_counter() - t0)
                warnings.warn(f"DAQP could not set up the QP: exit flag {flag}", stacklevel=2)
                return Solution(False, None, f"setup exitflag {flag}", 0, ms)
            if key is not None:
                self._models[key] = (model, equal)
                if len(self._models) > MAX_SOLVERS:
                    self._models.pop(next(iter(self._models)))
        else:
            model = entry[0]
            if same_matrices:
                model.update(f=mats.q, bupper=upper, blower=lower)
            else:
                model.update(H=mats.P + 1e-9 * np.eye(len(mats.q)), f=mats.q, A=mats.A,
                             bupper=upper, blower=lower)
        limit = self.ITER_LIMIT if iter_limit is None else max(int(iter_limit), 1)
        if model.settings["iter_limit"] != limit:
            model.settings = {"iter_limit": limit}
        try:
            x, _, exitflag, info = model.solve()
        except RuntimeError as exc:  # a workspace whose update failed: drop it, no solution
            self._models.pop(key, None)
            ms = 1e3 * (time.perf_counter() - t0)
            warnings.warn(f"DAQP could not solve the QP: {exc}", stacklevel=2)
            return Solution(False, None, f"error: {exc}", 0, ms)
        ms = 1e3 * (time.perf_counter() - t0)
        found = exitflag >= 1
        if not found:
            warnings.warn(f"DAQP did not solve the QP: exit flag {exitflag}", stacklevel=2)
        status = ITERATION_LIMIT if exitflag == -4 else f"exitflag {exitflag}"  # -4: limit
        return Solution(found, np.array(x) if found else None, status,
                        int(info.get("iterations", 0)), ms)


def make_backend(name: str) -> Backend:
    """Backend by name: "daqp" (default) or "osqp"."""
    if name == "osqp":
        return OsqpBackend()
    if name == "daqp":
        return DaqpBackend()
    raise ValueError(f"unknown QP solver {name!r} (choose daqp or osqp)")
