"""Executors: where the GA's evaluations run. Given a task, they know nothing of tuning.

All executors have one interface (:class:`Executor`): ``start(task)`` once per run, then
``map(xs)`` per generation, which returns ``task(x)`` for every x, in order, and never
raises for a candidate: a task that raises, or whose worker keeps dying, gives
``task.failure(x, message)``. A task is a picklable callable with that ``failure`` method
(:class:`Task`); one with ``files`` and ``with_files`` (:class:`ShippedFiles`) has its
files shipped to remote workers.

* :class:`InlineExecutor`: in this process (``--workers 0``), for debugging and tests;
* :class:`ProcessExecutor`: N worker processes on this machine (``--workers N``). Each
  worker gets the task once (pool initializer) and keeps what the task keeps per process
  (the tuning task: its evaluator, so the FMUs are extracted and the GH2 problem compiled
  once per worker). A worker that dies breaks the pool: the pool is rebuilt and the
  unfinished candidates resubmitted (each up to ``max_retries`` times);
* :class:`DaskExecutor`: a Dask distributed cluster (``--scheduler ADDRESS``). The task's
  files travel as bytes inside a worker plugin, which writes them into each worker's local
  folder when the worker starts (and again on a restarted worker); the task is pointed at
  those copies there. No FMU object is ever pickled. The scheduler reschedules the tasks
  of a worker that dies (up to ``distributed.scheduler.allowed-failures``); ``retries``
  resubmits tasks that raised; a task that still fails is ``task.failure``.

Worker processes are started with ``spawn`` (no fork of a process that has FMU libraries
loaded). The package must be importable on the workers (same environment).
"""

from __future__ import annotations

import hashlib
import multiprocessing
import os
import shutil
import signal
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from fuzzyride.checks import check_int
from fuzzyride.cosim import interrupts
from fuzzyride.files import atomic_write

OnResult = Callable[[int, Any], None]


class Task(Protocol):
    """What an executor runs: ``task(x)`` -> result, ``task.failure(x, message)`` -> the
    result of a candidate that could not be run. Picklable (sent to workers)."""

    def __call__(self, x: tuple[float, ...]) -> Any: ...

    def failure(self, x: tuple[float, ...], message: str) -> Any: ...


@runtime_checkable
class ShippedFiles(Protocol):
    """A task whose files (role -> path) remote workers need: ``with_files`` gives the same
    task pointed at copies of them (role -> path on the worker)."""

    @property
    def files(self) -> dict[str, str]: ...

    def with_files(self, paths: dict[str, str]) -> Any: ...


class ShipsFMUs:
    """``files`` and ``with_files`` (:class:`ShippedFiles`) for a frozen dataclass task
    whose ``fmus`` field holds the plant and controller FMU paths (and the vehicle plant's,
    shipped when a task's ``files`` names it)."""

    @property
    def files(self) -> dict[str, str]:
        return {"plant": str(self.fmus.plant), "controller": str(self.fmus.controller)}

    def with_files(self, paths: dict[str, str]):
        from dataclasses import replace

        from fuzzyride.fmus.build import FMUPaths

        return replace(self, fmus=FMUPaths(plant=paths["plant"], controller=paths["controller"],
                                           vehicle=paths.get("vehicle")))


class Executor(ABC):
    """Runs a task over candidate vectors; see the module docstring."""

    workers: int = 0

    def __init__(self):
        self.task: Task | None = None

    def start(self, task: Task) -> None:
        """Bind the run's task (call before :meth:`map`; may be called again for another
        run)."""
        self.task = task

    def _check_started(self) -> Task:
        if self.task is None:
            raise RuntimeError(f"{type(self).__name__}.map before start(task)")
        return self.task

    @abstractmethod
    def map(self, xs: Sequence[Sequence[float]], on_result: OnResult | None = None
            ) -> list:
        """One result per candidate, in the order of ``xs``. ``on_result(i, result)`` is
        called as each one arrives (in completion order)."""

    def close(self) -> None:  # noqa: B027 - nothing to free by default
        """Free the workers (idempotent)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class InlineExecutor(Executor):
    """Evaluations in this process, one after the other."""

    workers = 0

    def map(self, xs, on_result=None):
        task = self._check_started()
        out = []
        for i, x in enumerate(xs):
            x = _vector(x)
            try:
                ev = task(x)
            except Exception as exc:  # noqa: BLE001 - a candidate must never end the run
                ev = task.failure(x, f"{type(exc).__name__}: {exc}")
            out.append(ev)
            if on_result is not None:
                on_result(i, ev)
        return out


# ----------------------------------------------------------------- local processes
def _vector(x) -> tuple[float, ...]:
    return tuple(float(v) for v in np.asarray(x, dtype=float))


_worker_task: Task | None = None


def _init_process_worker(task: Task, parent: int | None = None) -> None:
    global _worker_task
    _worker_task = task
    # Ctrl-C reaches the whole process group: the parent stops the run, a worker must
    # not die inside an FMU call
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if parent is not None:
        threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True,
                         name="fuzzyride-parent-watch").start()


def _exit_with_parent(parent: int, every: float = 0.5) -> None:
    """A worker whose parent died (killed, even by SIGKILL, so no shutdown reached it)
    would live on as an orphan: end it once it has been re-parented."""
    while os.getppid() == parent:
        time.sleep(every)
    os._exit(0)


def _process_task(x: tuple[float, ...]):
    if _worker_task is None:  # pragma: no cover - the initializer always runs first
        raise RuntimeError("worker process without a task")
    return _worker_task(x)


class ProcessExecutor(Executor):
    """``workers`` local worker processes (spawned), each with its own evaluator.

    Args:
        workers: number of processes (>= 1)
        max_retries: how often a candidate is resubmitted after its worker died
    """

    def __init__(self, workers: int, *, max_retries: int = 2):
        super().__init__()
        self.workers = check_int("workers", workers, 1)
        check_int("max_retries", max_retries, 0)
        self.max_retries = max_retries
        self.pool_restarts = 0
        self._pool: ProcessPoolExecutor | None = None

    def start(self, task):
        if task != self.task:
            self._shutdown()
        super().start(task)

    def _new_pool(self) -> ProcessPoolExecutor:
        task = self._check_started()
        return ProcessPoolExecutor(
            max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_process_worker, initargs=(task, os.getpid()))

    def worker_pids(self) -> list[int]:
        """Process ids of the live workers (for tests and monitoring)."""
        procs = getattr(self._pool, "_processes", None) or {}
        return [p.pid for p in procs.values() if p.is_alive()]

    def map(self, xs, on_result=None):
        task = self._check_started()
        xs = [_vector(x) for x in xs]
        results: list = [None] * len(xs)
        attempts = [0] * len(xs)
        pending = list(range(len(xs)))
        while pending:
            if self._pool is None:
                self._pool = self._new_pool()
            futures = {self._pool.submit(_process_task, xs[i]): i for i in pending}
            broken: list[int] = []
            not_done = set(futures)
            try:
                while not_done:
                    done, not_done = wait(not_done, return_when=FIRST_COMPLETED)
                    for fut in done:
                        i = futures[fut]
                        try:
                            ev = fut.result()
                        except BrokenProcessPool:
                            broken.append(i)
                            continue
                        except Exception as exc:  # noqa: BLE001 - e.g. unpicklable result
                            ev = task.failure(xs[i], f"{type(exc).__name__}: {exc}")
                        results[i] = ev
                        if on_result is not None:
                            on_result(i, ev)
                    interrupts.check()
            except BaseException:
                self._shutdown()
                raise
            pending = []
            if broken:  # a worker died: fresh pool, resubmit what did not finish
                self._shutdown()
                self.pool_restarts += 1
                for i in sorted(broken):
                    attempts[i] += 1
                    if attempts[i] > self.max_retries:
                        ev = task.failure(xs[i], f"worker process died {attempts[i]} "
                                          "times while evaluating this candidate")
                        results[i] = ev
                        if on_result is not None:
                            on_result(i, ev)
                    else:
                        pending.append(i)
        return results  # type: ignore[return-value]

    def _shutdown(self) -> None:
        if self._pool is not None:
            pool, self._pool = self._pool, None
            pool.shutdown(wait=False, cancel_futures=True)

    def close(self) -> None:
        if self._pool is not None:
            pool, self._pool = self._pool, None
            pool.shutdown(wait=True, cancel_futures=True)


# --------------------------------------------------------------------------- Dask
def _make_plugin(files: dict[str, tuple[str, bytes]], digest: str):
    from distributed.diagnostics.plugin import WorkerPlugin

    class _Plugin(FilesPlugin, WorkerPlugin):
        pass

    return _Plugin(files, digest)


class FilesPlugin:
    """Dask worker plugin carrying a task's files as bytes (role -> (file name, bytes)); on
    each worker (also one that joins or restarts later) it writes them into the worker's
    local folder once, and tasks find their paths (role -> path) in ``paths``."""

    idempotent = True

    def __init__(self, files: dict[str, tuple[str, bytes]], digest: str):
        self.files = files
        self.digest = digest
        self.paths: dict[str, str] | None = None
        self._folder: Path | None = None

    def __reduce__(self):  # rebuilt on the worker as a distributed WorkerPlugin
        return (_make_plugin, (self.files, self.digest))

    def setup(self, worker) -> None:
        folder = Path(worker.local_directory) / f"fuzzyride-files-{self.digest[:16]}"
        folder.mkdir(parents=True, exist_ok=True)
        paths = {}
        for role, (name, data) in self.files.items():
            path = folder / name
            if not path.is_file() or path.stat().st_size != len(data):
                atomic_write(path, data)
            paths[role] = str(path)
        self._folder = folder
        self.paths = paths

    def teardown(self, worker) -> None:
        if self._folder is not None:
            shutil.rmtree(self._folder, ignore_errors=True)


def _dask_task(task: Task, x: tuple[float, ...], plugin: str | None):
    if plugin is not None:
        from distributed import get_worker

        task = task.with_files(get_worker().plugins[plugin].paths)
    return task(x)


class DaskExecutor(Executor):
    """Evaluations on a Dask distributed cluster.

    Args:
        address: scheduler address (e.g. ``tcp://127.0.0.1:8786``); or give ``client``
        client: an existing ``distributed.Client`` (not closed by :meth:`close`)
        retries: resubmissions of a task that raised (Dask's ``retries``)
        timeout: seconds to wait for the scheduler
    """

    def __init__(self, address: str | None = None, *, client=None, retries: int = 2,
                 timeout: float = 30.0):
        super().__init__()
        if (address is None) == (client is None):
            raise ValueError("give either a scheduler address or a client")
        self.address = address
        self.retries = retries
        self.timeout = timeout
        self._client = client
        self._own_client = client is None
        self._plugin: str | None = None

    @property
    def client(self):
        if self._client is None:
            from distributed import Client

            try:
                self._client = Client(self.address, timeout=self.timeout,
                                      set_as_default=False)
            except OSError as exc:
                raise OSError(f"cannot reach the Dask scheduler at {self.address}: "
                              f"{exc}") from None
        return self._client

    @property
    def workers(self) -> int:  # type: ignore[override]
        return len(self.client.scheduler_info(n_workers=-1).get("workers", {}))

    def start(self, task):
        super().start(task)
        if not isinstance(task, ShippedFiles):
            self._plugin = None
            return
        files = {role: (Path(p).name, Path(p).read_bytes()) for role, p in task.files.items()}
        h = hashlib.sha256()
        for role in sorted(files):
            h.update(role.encode())
            h.update(files[role][1])
        digest = h.hexdigest()
        name = f"fuzzyride-files-{digest[:16]}"
        if name != self._plugin:
            self.client.register_plugin(_make_plugin(files, digest), name=name)
            self._plugin = name

    def map(self, xs, on_result=None):
        from distributed import as_completed

        task = self._check_started()
        xs = [_vector(x) for x in xs]
        n = len(xs)
        futures = self.client.map(_dask_task, [task] * n, xs, [self._plugin] * n,
                                  retries=self.retries, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list = [None] * n
        try:
            for fut in as_completed(futures, loop=self.client.loop):
                i = index[fut.key]
                try:
                    ev = fut.result()
                except Exception as exc:  # noqa: BLE001 - KilledWorker, lost worker, ...
                    ev = task.failure(xs[i], f"Dask task failed: {type(exc).__name__}: {exc}")
                results[i] = ev
                if on_result is not None:
                    on_result(i, ev)
                interrupts.check()
        except BaseException:
            self.client.cancel(futures)
            raise
        return results

    def close(self) -> None:
        if self._client is not None and self._own_client:
            client, self._client = self._client, None
            try:
                if self._plugin is not None:
                    client.unregister_worker_plugin(self._plugin)
            except Exception:  # noqa: BLE001 - closing anyway
                pass
            client.close()
        self._plugin = None


def make_executor(workers: int = 1, scheduler: str | None = None,
                  timeout: float = 30.0) -> Executor:
    """The executor of the CLI flags: Dask at ``scheduler`` if given (giving up after
    ``timeout`` seconds when it cannot be reached), else ``workers`` local processes (0:
    this process)."""
    if scheduler:
        return DaskExecutor(scheduler, timeout=timeout)
    check_int("workers", workers, 0)
    return InlineExecutor() if workers == 0 else ProcessExecutor(workers)
