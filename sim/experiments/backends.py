"""Where a map's tasks run: a local process pool (default) or a Ray cluster.

Both run the same function, :func:`pushsim.sim.experiments.pushmap.run_task`, on the
same tasks, and a cell's result depends only on its task's inputs (lockstep probes
from a deterministic snapshot), so the backends give the same cells bit for bit.

* ``local``: ``jobs`` worker processes (``spawn``); each task reports its cells one
  by one through a queue, so they are cached and counted as they finish.
* ``ray``: the tasks as Ray tasks (``pip install "pushsim[cluster]"``), on the
  cluster at ``address`` or, with none, on a local Ray instance of ``jobs`` CPUs;
  cells are cached and counted as their task finishes.

A task that fails because its worker died (or a Ray node went away) is retried once
with the cells it had not reported; a second failure is returned with its reason.

Interrupted (Ctrl-C, or SIGTERM raised as an exception by the CLI), the workers are
stopped at once, not awaited: they ignore SIGINT and SIGTERM themselves (a Ctrl-C or a
signal to the process group reaches them too), so that only the map's own process
decides, and the cells already recorded stay cached.
"""

from __future__ import annotations

import os
import queue as queue_mod
import signal
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager, suppress
from multiprocessing import get_context
from multiprocessing.managers import SyncManager
from pathlib import Path

from pushsim.sim.config.scenario import Model, Profile, Scenario
from pushsim.sim.config.strategy import Strategy
from pushsim.sim.experiments.probe import PUSH_BODY
from pushsim.sim.planning.planner_process import one_blas_thread

Task = tuple[str, list[float]]
RETRIES = 1


class BackendError(RuntimeError):
    """The backend cannot run here (Ray missing, or its cluster unreachable)."""


FAULT_ENV = "PUSHSIM_MAP_FAULT"  # fault injection for tests: "always", or "once:<marker file>"


def _inject_fault() -> None:
    """Die like a killed worker when ``PUSHSIM_MAP_FAULT`` asks (tests of the retry)."""
    fault = os.environ.get(FAULT_ENV, "")
    if fault == "always":
        os._exit(70)
    if fault.startswith("once:"):
        marker = Path(fault[len("once:"):])
        try:
            marker.touch(exist_ok=False)
        except FileExistsError:
            return
        os._exit(70)


def _ignore_interrupts() -> None:
    """A worker's (and the queue manager's) start: SIGINT and SIGTERM are its caller's.

    Ctrl-C, or a SIGTERM to the process group, reaches every process at once; the caller
    alone acts on it and stops the workers (:func:`_stop`), so that no worker's death is
    taken for a failed task, and no worker prints a traceback.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Stop the pool's workers now: cancel what has not started, kill what runs.

    ``shutdown`` alone would wait for the running tasks (minutes on the robot); Python
    3.11 has no public way to end them, hence the pool's process table.
    """
    procs = list((getattr(pool, "_processes", None) or {}).values())  # shutdown drops them
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.kill()
    for proc in procs:
        proc.join(timeout=5.0)


@contextmanager
def worker_pool(jobs: int, ctx=None) -> Iterator[ProcessPoolExecutor]:
    """A pool of ``jobs`` worker processes (one BLAS thread each), stopped on an interrupt.

    The workers ignore SIGINT and SIGTERM, so an interrupt is the calling process's
    alone; when it (or any exception) leaves the block, the workers are stopped at once
    (:func:`_stop`) rather than awaited, and the exception goes on. Left normally, the
    pool is shut down after its tasks.
    """
    with one_blas_thread():  # the workers start at submit, in this environment
        pool = ProcessPoolExecutor(jobs, mp_context=ctx or get_context("spawn"),
                                   initializer=_ignore_interrupts)
        try:
            yield pool
        except BaseException:
            _stop(pool)
            raise
        pool.shutdown(wait=True)


def _worker(args: tuple, q) -> list[dict]:
    from pushsim.sim.experiments.pushmap import run_task

    _inject_fault()
    scenario, model, strategy, phase, angles, tol, regimes, body, lip_like, profile = args
    return run_task(scenario, model, strategy, phase, angles, tol,
                    report=None if q is None else q.put, regimes=regimes, body=body,
                    lip_like=lip_like, profile=profile)


def run_tasks(tasks: list[Task], scenario: Scenario, model: Model, strategy: Strategy, tol: float,
              jobs: int, backend: str, address: str | None,
              record: Callable[[dict], None], regimes: bool = False,
              body: str | None = PUSH_BODY, lip_like: tuple[str, ...] = (),
              profile: Profile = "half_sine") -> list[tuple[Task, str]]:
    """Run every task, calling ``record`` with each finished cell; the tasks that failed."""
    if not tasks:
        return []
    extra = (tol, regimes, body, tuple(lip_like), profile)
    if backend == "ray":
        return _ray(tasks, scenario, model, strategy, extra, jobs, address, record)
    return _local(tasks, scenario, model, strategy, extra, jobs, record)


def _remaining(task: Task, seen: set) -> Task:
    phase, angles = task
    return phase, [a for a in angles if (phase, a) not in seen]


def _local(tasks, scenario, model, strategy, extra, jobs, record) -> list[tuple[Task, str]]:
    ctx = get_context("spawn")
    seen: set = set()
    failed: list[tuple[Task, str]] = []
    attempts = {i: 0 for i in range(len(tasks))}
    todo = dict(enumerate(tasks))
    manager = SyncManager(ctx=ctx)
    manager.start(initializer=_ignore_interrupts)
    with manager:
        q = manager.Queue()

        def drain(timeout: float = 0.0) -> None:
            """Record every cell the workers have sent, waiting up to ``timeout`` for one.

            A cell is recorded (and cached) the moment it is done, not when its task ends.
            """
            while True:
                try:
                    cell = q.get(timeout=timeout) if timeout else q.get_nowait()
                except queue_mod.Empty:
                    return
                timeout = 0.0
                if (cell["phase"], cell["angle"]) not in seen:
                    seen.add((cell["phase"], cell["angle"]))
                    record(cell)

        while todo:
            broken: str | None = None
            try:
                with worker_pool(min(jobs, len(todo)), ctx) as pool:
                    futures = {pool.submit(_worker, (scenario, model, strategy, *t, *extra), q): i
                               for i, t in todo.items()}
                    pending = set(futures)
                    while pending:
                        drain(timeout=0.5)
                        finished = {f for f in pending if f.done()}
                        pending -= finished
                        for f in finished:
                            i = futures[f]
                            try:
                                cells = f.result()
                            except BrokenProcessPool as exc:
                                broken = f"worker died: {exc}"
                                continue
                            except Exception as exc:  # noqa: BLE001 - a cell's own error
                                broken = broken or f"{type(exc).__name__}: {exc}"
                                attempts[i] = RETRIES  # not a dead worker: do not retry
                                failed.append((todo.pop(i), broken))
                                continue
                            for cell in cells:
                                if (cell["phase"], cell["angle"]) not in seen:
                                    seen.add((cell["phase"], cell["angle"]))
                                    record(cell)
                            todo.pop(i, None)
            except BaseException:  # an interrupt: the workers are stopped; keep what they sent
                with suppress(OSError, EOFError):  # (the queue's manager may be gone too)
                    drain()
                raise
            drain()
            for i in list(todo):
                rest = _remaining(todo[i], seen)
                if not rest[1]:
                    todo.pop(i)
                elif attempts[i] >= RETRIES:
                    failed.append((rest, broken or "worker died"))
                    todo.pop(i)
                else:
                    attempts[i] += 1
                    todo[i] = rest
    return failed


def connect_ray(address: str | None, jobs: int):
    """Start or join Ray; the module, ready.

    Raises:
        BackendError: Ray is not installed, or the cluster at ``address`` cannot be reached.
    """
    try:
        import ray
    except ImportError:
        raise BackendError("--backend ray needs Ray: pip install \"pushsim[cluster]\" "
                           "(or pip install -e \".[cluster]\" in a checkout)") from None
    if address and address != "auto":
        _check_reachable(address)
    if not ray.is_initialized():
        try:
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=jobs, include_dashboard=False, log_to_driver=False)
        except Exception as exc:  # noqa: BLE001 - Ray raises several kinds here
            raise BackendError(f"--address {address}: cannot reach a Ray cluster there "
                               f"({type(exc).__name__}: {exc})") from None
    return ray


def _check_reachable(address: str, timeout: float = 3.0) -> None:
    """Fail fast on a cluster address nothing listens on (``ray.init`` retries for minutes).

    Raises:
        BackendError: No TCP connection to the address within ``timeout`` seconds.
    """
    import socket

    hostport = address.split("://", 1)[-1]
    host, _, port = hostport.rpartition(":")
    try:
        with socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout):
            return
    except (OSError, ValueError) as exc:
        raise BackendError(f"--address {address}: cannot reach a Ray cluster there "
                           f"({type(exc).__name__}: {exc})") from None


def _ray(tasks, scenario, model, strategy, extra, jobs, address, record):
    ray = connect_ray(address, jobs)
    pending: list = []
    try:
        remote = ray.remote(num_cpus=1, max_retries=RETRIES)(_worker)
        refs = {remote.remote((scenario, model, strategy, *t, *extra), None): t
                for t in tasks}
        failed = []
        pending = list(refs)
        while pending:
            finished, pending = ray.wait(pending, num_returns=1)
            for ref in finished:
                try:
                    cells = ray.get(ref)
                except Exception as exc:  # noqa: BLE001 - a lost node or a cell's own error
                    failed.append((refs[ref], f"{type(exc).__name__}: {exc}"))
                    continue
                for cell in cells:
                    record(cell)
        return failed
    except BaseException:  # an interrupt: the tasks still running are stopped
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    finally:
        if not address:  # the local instance this map started
            ray.shutdown()
