"""The planner in its own OS process, as in the paper's software system (its Fig. 6).

The controller sends a :class:`pushsim.planner.planner.Request` and receives a
:class:`pushsim.planner.planner.Plan` (NamedTuples of small numpy arrays, pickled over a
``multiprocessing`` pipe). Modes:

* ``lockstep`` (default): the simulation waits for each plan, so a run is
  bit-for-bit reproducible;
* ``realtime``: the controller never waits; a plan is applied when it arrives
  (its latency is recorded) and the simulation is paced to the wall clock by the
  caller;
* ``inprocess``: no process, for debugging and profiling.

A finished lockstep run hands its process to the next run of the same process (a pool of
one): :meth:`PlannerClient.close` keeps it, and the next client resets it with a new
Planner on its own clock and options, so runs one after another (capability searches,
map workers, the tests) skip the ~1 s a new process spends in its imports, and plan as
with a new process. The lockstep process runs on Linux's SCHED_BATCH policy
(:func:`_batch`).

Faults: if the planner process dies, or a lockstep reply does not come within
``timeout``, the client counts a fault, kills and restarts the process, and
returns nothing — the controller walks on the plan in force. A run never hangs.

:meth:`PlannerClient.fork` (lockstep) forks the planner process itself
(``os.fork``): the copy holds the same warm starts, duals, cached solvers and
adaptive rho, so it answers the same requests with bit-identical plans. A push's
unperturbed "shadow" (pushsim.sim.plants.wholebody) plans with it; a fresh planner would differ
from the run's by solver tolerance, millimetres, and read as a response.
"""

from __future__ import annotations

import contextlib
import gc
import multiprocessing as mp
import os
import signal
import sys
import time
from collections.abc import Iterator
from multiprocessing import reduction
from multiprocessing.connection import Connection
from typing import Literal, NamedTuple

from pushsim.planner.gait import Timing
from pushsim.planner.planner import Options, Plan, Planner, Request

Mode = Literal["lockstep", "realtime", "inprocess"]
FIRST_TIMEOUT = 30.0  # [s] the first reply includes the child's imports and solver setup


class PlannerStartError(RuntimeError):
    """The planner process could not start (it exited before its first plan)."""


class _Reset(NamedTuple):
    """Message: plan from now on with a new Planner on this clock and these options."""

    timing: Timing
    options: Options


# Lockstep planner processes a finished run handed back, per owning process id (a forked
# child must not share its parent's): the next run of this process resets one instead of
# spawning one, which costs the child's imports (~1 s here) before the first plan.
_POOL: dict[int, list[tuple[mp.process.BaseProcess, Connection]]] = {}
POOL_SIZE = 1  # idle planner processes kept per process (runs in a process come one by one)
GC_YOUNG = 700  # new container objects before the young generations are collected (Python's
#                 own first threshold), checked after each plan is sent
GC_FULL = 1000  # plans between full collections (10 s of re-plans at 100 Hz)


class _Fork(NamedTuple):
    """Message: fork; the copy serves the connection whose descriptor follows."""

    resend_last: bool  # the copy first sends the last plan (a request was in flight)


def _batch() -> None:
    """Put this process on Linux's SCHED_BATCH policy: its wake-ups preempt no one.

    A pipe write wakes its reader synchronously: Linux ran the woken planner on the
    writer's core, and the controller waited on its own write until the plan was sent. In
    lockstep the two processes took turns instead of overlapping (each write took 2.6 ms,
    the re-plan's time, on this 2-core machine; a whole run 20 % longer). A batch task does
    not preempt on wake-up, so the idle core takes the planner instead. Scheduling only:
    a lockstep run's plans, and so its result, are the same. Where the policy is not
    available nothing changes.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    except (AttributeError, OSError):
        pass


# The environment variables that size the BLAS/OpenMP thread pools of the libraries numpy
# and scipy may load, read once when the library loads.
_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Within: processes started get single-threaded BLAS (their environment at spawn).

    For the planner process, and the experiments' worker pools (whose runs each start one).
    The planner's matrices are small (tens of rows). With a thread pool, OpenBLAS's idle
    workers spin between calls: on this 2-core machine the planner process burned 12-16 s
    of CPU in a 6 s run whose planning took 3-4 s, on the core the controller and the
    other runs needed. A single thread does the same arithmetic in the same order. The
    variables are set only for the start, then restored: the caller's own process keeps
    its pools.
    """
    saved = {k: os.environ.get(k) for k in _THREAD_VARS}
    os.environ.update({k: "1" for k in _THREAD_VARS})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _collect_after_send(served: int) -> None:
    """The garbage collector's work, done once a plan has gone (GC_YOUNG, GC_FULL).

    Python's automatic collections strike wherever an allocation tips a count, inside a
    planner cycle too: a full one over the planner's caches took 44 ms, the youngest up
    to 6 ms. With them off, the young generations are collected here, after the plan
    was sent, while the controller works; the full collection every GC_FULL requests
    (10 s of re-plans). Nothing the planner computes depends on when garbage goes.
    """
    if served % GC_FULL == 0:
        gc.collect()
    elif gc.get_count()[0] > GC_YOUNG:
        gc.collect(1)


def _serve(conn: Connection, timing: Timing, options: Options, batch: bool = False) -> None:
    """Child process: answer requests until the pipe closes (``batch``: see :func:`_batch`)."""
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # forked copies are reaped by the kernel
    # Ctrl-C reaches the whole process group: the run decides, and stops this process as
    # it unwinds (or, gone, its pipe closes); the planner never prints a traceback of it
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # SIGTERM ends it, whatever its parent ignores (a map's or an ablation's worker ignores
    # SIGTERM, and a spawned child inherits that): its parent's exit terminates it so
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if batch:
        _batch()
    gc.disable()  # collections after each plan is sent (_collect_after_send), not inside one
    served = 0
    planner = Planner(timing, options)
    last: Plan | None = None
    forked = False
    try:
        while True:
            try:
                req = conn.recv()
                if isinstance(req, _Fork):
                    fd = reduction.recv_handle(conn)
                    if os.fork() != 0:  # the original serves on
                        os.close(fd)
                        continue
                    forked = True
                    conn.close()
                    conn = Connection(fd)
                    if req.resend_last:
                        conn.send(last)
                    continue
                if isinstance(req, _Reset):  # a new run (the pool): a fresh planner
                    planner, last = Planner(req.timing, req.options), None
                    continue
            except (EOFError, OSError):
                return
            if req is None:
                return
            try:
                last = planner.plan(req)
                conn.send(last)
            except (BrokenPipeError, OSError):  # the controller went away
                return
            except Exception as exc:  # a bug: one line, not a traceback over the run's output
                from pushsim.sim.outputs.bugreport import save

                print(f"planner process: a bug in pushsim ({type(exc).__name__}: {exc}); "
                      f"please report it with {save(exc, 'the planner process')}; the run "
                      "goes on with a new planner process", file=sys.stderr, flush=True)
                return  # the client counts the fault and restarts it
            served += 1
            _collect_after_send(served)
    finally:
        if forked:  # a fork must not run its parent's multiprocessing exit handlers
            os._exit(0)


class PlannerClient:
    """The controller's side: same ``plan`` / ``due`` / ``solver_name`` as a Planner.

    ``plan`` returns None when there is no new plan (realtime: still computing; or a
    fault); the caller then keeps the plan in force.
    """

    def __init__(self, timing: Timing, options: Options, mode: Mode = "lockstep",
                 timeout: float = 2.0):
        self.timing, self.options, self.mode, self.timeout = timing, options, mode, timeout
        self._local = Planner(timing, options)  # due(); and the inprocess mode
        self.faults = 0
        self.restarts = 0
        self.latencies: list[float] = []  # [s] realtime: request -> plan applied
        self.wait = 0.0  # [s] the controller spent sending requests and waiting for plans
        self._proc: mp.process.BaseProcess | None = None
        self._conn: Connection | None = None
        self._sent: float | None = None  # wall time of the outstanding request
        self._fresh = True
        self._result: Plan | None = None
        if mode != "inprocess":
            self._start()

    @property
    def solver_name(self) -> str:
        """Name of the QP backend."""
        return self._local.solver_name

    @property
    def process(self) -> mp.process.BaseProcess | None:
        """The planner process (None in-process)."""
        return self._proc

    def due(self, t: float) -> bool:
        """Whether a re-plan at t is worth making (see Planner.due)."""
        return self._local.due(t)

    def adopt(self, timing: Timing) -> None:
        """Plan on a re-timed gait clock (see Planner.adopt).

        The process gets it with the next request (``Request.timing``), a restarted one
        from the start.
        """
        self.timing = timing
        self._local.adopt(timing)

    def _start(self) -> None:
        idle = _POOL.get(os.getpid(), [])
        while self.mode == "lockstep" and idle:  # a process a finished run handed back
            proc, conn = idle.pop()
            try:
                if not proc.is_alive():
                    raise OSError
                conn.send(_Reset(self.timing, self.options))
            except OSError:
                conn.close()
                proc.kill()
                continue
            self._proc, self._conn, self._sent, self._fresh = proc, conn, None, True
            return
        ctx = mp.get_context("spawn")
        ours, theirs = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(theirs, self.timing, self.options,
                                                      self.mode == "lockstep"),
                                 daemon=True, name="pushsim-planner")
        with one_blas_thread():
            self._proc.start()
        theirs.close()
        self._conn = ours
        self._sent = None
        self._fresh = True

    def fork(self) -> PlannerClient:
        """A client of an exact copy of this planner process (lockstep only).

        A request in flight is answered to both: the copy first sends the same plan,
        which the new client's :meth:`collect` returns.

        Raises:
            ValueError: not in lockstep mode.
        """
        if self.mode != "lockstep":
            raise ValueError(f"fork needs the lockstep planner, not {self.mode!r}")
        twin = PlannerClient.__new__(PlannerClient)
        twin.__dict__.update(self.__dict__)
        twin.faults = twin.restarts = 0
        twin.latencies = []
        twin.wait = 0.0
        twin._proc = None  # a grandchild: not ours to join; it exits when its pipe closes
        twin._result = None
        assert self._conn is not None and self._proc is not None
        ours, theirs = mp.get_context("spawn").Pipe()
        try:
            self._conn.send(_Fork(self._sent is not None))
            reduction.send_handle(self._conn, theirs.fileno(), self._proc.pid)
        except OSError:
            ours.close()
            self._fault()
            twin._conn = None
            twin._start()
            return twin
        finally:
            theirs.close()
        twin._conn = ours
        return twin

    def _fault(self) -> None:
        self.faults += 1
        if self._proc is not None:
            self._proc.kill()
            self._proc.join(timeout=5.0)
        if self._conn is not None:
            self._conn.close()
        self.restarts += 1
        self._start()

    def plan(self, req: Request) -> Plan | None:
        """A plan for ``req`` (lockstep, inprocess) or the latest one to arrive (realtime).

        Realtime waits like lockstep until the first plan has arrived: the controller
        cannot start without one.
        """
        if self.mode == "inprocess":
            return self._local.plan(req)
        if self.mode == "lockstep" or self._fresh:
            return self._blocking(req)
        return self._latest(req)

    def submit(self, req: Request) -> None:
        """Start a re-plan (lockstep: sent to the process; in-process: computed now)."""
        if self.mode == "inprocess":
            self._result = self._local.plan(req)
            return
        assert self._conn is not None
        t0 = time.perf_counter()
        try:
            self._conn.send(req)
            self._sent = time.perf_counter()
        except OSError:
            self._fault()
        self.wait += time.perf_counter() - t0

    def collect(self) -> Plan | None:
        """The plan of the last submit (lockstep waits for it; None after a fault)."""
        if self.mode == "inprocess":
            out, self._result = self._result, None
            return out
        if self._sent is None:  # the submit itself failed
            return None
        return self._blocking(None)

    def _blocking(self, req: Request | None) -> Plan | None:
        t0 = time.perf_counter()
        try:
            return self._blocking_reply(req)
        finally:
            self.wait += time.perf_counter() - t0

    def _blocking_reply(self, req: Request | None) -> Plan | None:
        assert self._conn is not None
        try:
            if self._sent is None and req is not None:
                self._conn.send(req)
                self._sent = time.perf_counter()
            if not self._conn.poll(FIRST_TIMEOUT if self._fresh else self.timeout):
                self._fault()
                return None
            out = self._conn.recv()
        except (EOFError, OSError):
            self._check_started()
            self._fault()
            return None
        if self.mode == "realtime" and self._sent is not None and not self._fresh:
            # (a fresh process's first plan, which the controller waits for, is its start-up)
            self.latencies.append(time.perf_counter() - self._sent)
        self._sent = None
        self._fresh = False
        return out

    def _check_started(self) -> None:
        """A new process that exits before its first plan will not do better restarted.

        Raises:
            PlannerStartError: It exited by itself (not killed) before its first plan.
        """
        proc = self._proc
        if not self._fresh or proc is None:
            return
        proc.join(timeout=5.0)
        if proc.exitcode is not None and proc.exitcode > 0:
            raise PlannerStartError(
                f"the planner process exited with code {proc.exitcode} before its first plan "
                "(its error is printed above). If a script started the run, the call must be "
                "under `if __name__ == \"__main__\":`: the planner process is started with "
                "`spawn`, which re-imports that script; or run with planner=\"inprocess\".")

    @property
    def in_flight(self) -> bool:
        """Realtime: a request has been sent and its plan has not arrived yet."""
        return self.mode == "realtime" and self._sent is not None

    def arrived(self) -> Plan | None:
        """Realtime: the plan of the request in flight if it has arrived (never waits).

        The walker asks every control tick, so that a plan is applied the tick it
        arrives, not at the next re-plan (10 ms later); None otherwise, or after a fault.
        """
        if self.mode != "realtime" or self._conn is None or self._sent is None or self._fresh:
            return None
        try:
            if not self._conn.poll(0):
                if time.perf_counter() - self._sent > self.timeout:  # stalled: restarted
                    self._fault()
                return None
            out = self._conn.recv()
        except (EOFError, OSError):
            self._fault()
            return None
        self.latencies.append(time.perf_counter() - self._sent)
        self._sent = None
        return out

    def _latest(self, req: Request) -> Plan | None:
        """Realtime: the plan that has arrived, if any (:meth:`arrived`).

        ``req`` is sent when no request is in flight.
        """
        faults = self.faults
        out = self.arrived()
        if self.faults != faults:  # stalled or dead: restarted, nothing to send to yet
            return None
        assert self._conn is not None
        if self._sent is None:
            try:
                self._conn.send(req)
                self._sent = time.perf_counter()
            except OSError:
                self._fault()
        return out

    def drop_pipe(self) -> None:
        """Close this process's end of the pipe without a word to the planner process.

        After the whole process forked (a push's shadow beside the run), the child plans
        on the pipe; the parent's copy of it goes, and the planner goes on for the child.
        """
        if self._conn is not None:
            self._conn.close()

    def close(self) -> None:
        """Stop the planner process, or (lockstep) hand it to the next run of this process.

        A lockstep process that is alive, with no reply left unread, goes to the pool (at
        most POOL_SIZE): the next client resets it with its own clock and options (a
        fresh Planner, so the next run is the same as with a new process).
        """
        if self._handed_back():
            self._proc = self._conn = None
            return
        if self._conn is not None:
            try:
                self._conn.send(None)
            except OSError:
                pass
            self._conn.close()
        if self._proc is not None:
            self._proc.join(timeout=2.0)
            if self._proc.is_alive():
                self._proc.kill()

    def _handed_back(self) -> bool:
        idle = _POOL.setdefault(os.getpid(), [])
        if self.mode != "lockstep" or self._proc is None or self._conn is None or \
                len(idle) >= POOL_SIZE or not self._proc.is_alive():
            return False
        try:
            if self._sent is not None:  # a pipelined request: its reply is not the next's
                if not self._conn.poll(self.timeout):
                    return False
                self._conn.recv()
                self._sent = None
        except (EOFError, OSError):
            return False
        idle.append((self._proc, self._conn))
        return True
