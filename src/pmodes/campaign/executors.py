"""Executors of a campaign behind one interface: serial, local processes, MPI (``mpi4py.futures``).

Each is a :class:`concurrent.futures.Executor`-like object used as a context manager, with ``submit`` and
``n_workers``; every worker runs ``initializer(*initargs)`` once before its first case (the campaign uses it
to compile the numba kernels on a tiny input). The campaign submits one case per task and keeps only a
small window in flight, so a worker that finishes early takes the next case (dynamic load balancing).

MPI is opt-in: :mod:`mpi4py` is imported only when an :class:`MPIExecutor` is entered, never by importing
pmodes. Under ``mpiexec -n N python -m mpi4py.futures -m pmodes campaign ... --executor mpi`` rank 0 runs the
campaign and the other N - 1 ranks are the workers; without ``mpiexec`` the pool spawns ``workers`` ranks.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import Future, ProcessPoolExecutor

EXECUTORS = ("serial", "process", "mpi")


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


class SerialExecutor:
    """Runs every task in the calling process, at submission; the reference for the other executors."""

    def __init__(self, initializer=None, initargs=()):
        self._initializer, self._initargs = initializer, initargs
        self.n_workers = 1

    def __enter__(self):
        if self._initializer is not None:
            self._initializer(*self._initargs)
        return self

    def __exit__(self, *exc):
        return False

    def submit(self, fn, *args, **kwargs) -> Future:
        future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # delivered through the future, as a pool would
            future.set_exception(exc)
        return future


class _PoolExecutor:
    """Shared shutdown and submit of the pool-backed executors (``self._pool`` set in ``__enter__``)."""

    def __exit__(self, exc_type, *exc):
        # On an error (KeyboardInterrupt included) do not wait for queued cases.
        self._pool.shutdown(wait=exc_type is None, cancel_futures=exc_type is not None)
        return False

    def submit(self, fn, *args, **kwargs) -> Future:
        return self._pool.submit(fn, *args, **kwargs)


class ProcessExecutor(_PoolExecutor):
    """A :class:`concurrent.futures.ProcessPoolExecutor` of ``workers`` processes (default: available cores).

    Workers are started with the ``spawn`` method: each begins from a fresh interpreter (no inherited locks
    or numba threads from the parent) and compiles its own kernels in the initializer, as an MPI rank does.
    """

    def __init__(self, workers=None, initializer=None, initargs=()):
        self.n_workers = int(workers) if workers else available_cores()
        self._pool = None
        self._args = dict(max_workers=self.n_workers, mp_context=multiprocessing.get_context("spawn"),
                          initializer=initializer, initargs=initargs)

    def __enter__(self):
        self._pool = ProcessPoolExecutor(**self._args)
        return self


class MPIExecutor(_PoolExecutor):
    """An :class:`mpi4py.futures.MPIPoolExecutor`; workers are the other MPI ranks (or spawned ones)."""

    def __init__(self, workers=None, initializer=None, initargs=()):
        self._workers = int(workers) if workers else None
        self._initializer, self._initargs = initializer, initargs
        self._pool = None
        self.n_workers = 1

    def __enter__(self):
        try:
            from mpi4py.futures import MPIPoolExecutor
        except ImportError as exc:  # mpi4py is optional (pip install maltese[mpi])
            raise RuntimeError("the mpi executor needs mpi4py (pip install 'maltese[mpi]')") from exc
        self._pool = MPIPoolExecutor(max_workers=self._workers, initializer=self._initializer,
                                     initargs=self._initargs)
        self.n_workers = int(self._pool.num_workers)
        return self



def make_executor(name: str, workers=None, initializer=None, initargs=()):
    """The executor called ``name`` (one of :data:`EXECUTORS`)."""
    if name == "serial":
        return SerialExecutor(initializer, initargs)
    if name == "process":
        return ProcessExecutor(workers, initializer, initargs)
    if name == "mpi":
        return MPIExecutor(workers, initializer, initargs)
    raise ValueError(f"unknown executor {name!r}; choose one of {', '.join(EXECUTORS)}")
