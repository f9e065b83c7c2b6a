"""Where independent checks run: this process, local worker processes, or a Dask cluster.

Sweeps of the design space (:mod:`.sweep`) and the configuration sweep of
``certify --max-boats`` hand the executor a picklable top-level function and a
list of JSON-ready tasks; the executor returns the results in task order.
Every task is computed from its own inputs only (the checker is deterministic
and uses no random numbers), so the results are the same bit for bit
whichever executor runs them; the tests compare them.

- :class:`SerialExecutor` runs tasks in this process (``workers=1``).
- :class:`ProcessExecutor` (the default) runs them in local worker processes,
  started with ``spawn`` so no worker inherits the parent's threads.
- :class:`DaskExecutor` runs them on a Dask distributed cluster: an existing
  one (``scheduler="tcp://host:8786"``) or a ``LocalCluster`` started for the
  run (``scheduler="local:N"``).  Dask is the optional extra ``cluster``
  (``pip install -e ".[cluster]"``).

A progress bar (tqdm) with an ETA is drawn on stderr unless ``progress`` is
False.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import re
import sys
from collections.abc import Callable, Iterable, Iterator

__all__ = ["Executor", "SerialExecutor", "ProcessExecutor", "DaskExecutor", "make_executor", "check_scheduler"]

_LOCAL = re.compile(r"^local:(\d{1,4})$")


def check_scheduler(scheduler) -> str | None:
    """Check a ``--scheduler`` value: None, ``local:N`` (1 <= N <= 1024) or a Dask scheduler address.

    Examples
    --------
    >>> check_scheduler("local:2"), check_scheduler("tcp://10.0.0.5:8786")
    ('local:2', 'tcp://10.0.0.5:8786')
    """
    if scheduler is None:
        return None
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise ValueError(f"scheduler={scheduler!r} must be 'local:N' or a Dask scheduler address such as "
                         "'tcp://host:8786'")
    s = scheduler.strip()
    m = _LOCAL.match(s)
    if m:
        n = int(m.group(1))
        if not 1 <= n <= 1024:
            raise ValueError(f"scheduler={scheduler!r}: the number of local workers must be from 1 to 1024")
        return s
    if s.startswith("local"):
        raise ValueError(f"scheduler={scheduler!r} must be 'local:N' with N a number of workers, e.g. 'local:2'")
    if any(c.isspace() for c in s) or len(s) > 500:
        raise ValueError(f"scheduler={scheduler!r} is not an address (e.g. 'tcp://host:8786' or 'host:8786')")
    return s


def _check_workers(workers) -> int:
    if workers is None:
        return max(1, os.cpu_count() or 1)
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= 1024:
        raise ValueError(f"workers={workers!r} must be an integer from 1 to 1024")
    return workers


class Executor:
    """Runs ``fn(task)`` for each task; subclasses say where.

    Attributes
    ----------
    name : str
        What runs the tasks (``"serial"``, ``"processes:2"``, ``"dask:local:2"``, ``"dask:tcp://..."``).
    workers : int
        How many tasks run at once.
    """

    name = "executor"
    workers = 1

    def imap(self, fn: Callable, tasks: Iterable) -> Iterator[tuple[int, object]]:
        """Yield ``(index, fn(task))`` as tasks finish (in any order)."""
        raise NotImplementedError

    def map(self, fn: Callable, tasks: list, *, progress: bool | str = False, done: Callable | None = None) -> list:
        """``[fn(t) for t in tasks]``, run by this executor, in task order.

        Parameters
        ----------
        fn : callable
            A picklable top-level function of one task.
        tasks : list
        progress : bool or str
            Draw a tqdm progress bar with an ETA on stderr (a string is its label).
        done : callable, optional
            ``done(index, result)`` is called as each task finishes (e.g. to store it).
        """
        tasks = list(tasks)
        out: list = [None] * len(tasks)
        bar = _bar(len(tasks), progress)
        try:
            for i, r in self.imap(fn, tasks):
                out[i] = r
                if done is not None:
                    done(i, r)
                if bar is not None:
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()
        return out

    def close(self) -> None:
        """Release the workers (the executor cannot be used afterwards)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _bar(total: int, progress):
    if not progress or total == 0:
        return None
    from tqdm import tqdm

    label = progress if isinstance(progress, str) else None
    return tqdm(total=total, desc=label, unit="pt", file=sys.stderr, dynamic_ncols=True, smoothing=0.1)


class SerialExecutor(Executor):
    """Run every task in this process, one after the other."""

    name = "serial"
    workers = 1

    def imap(self, fn, tasks):
        for i, t in enumerate(tasks):
            yield i, fn(t)


class ProcessExecutor(Executor):
    """Run tasks in ``workers`` local processes (``spawn``), started once and reused.

    Parameters
    ----------
    workers : int, optional
        Default the number of CPUs.
    """

    def __init__(self, workers: int | None = None):
        self.workers = _check_workers(workers)
        self.name = f"processes:{self.workers}"
        self._pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"))

    def imap(self, fn, tasks):
        futs = {self._pool.submit(fn, t): i for i, t in enumerate(tasks)}
        try:
            for f in concurrent.futures.as_completed(futs):
                yield futs[f], f.result()
        finally:
            for f in futs:
                f.cancel()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor(Executor):
    """Run tasks on a Dask distributed cluster.

    Parameters
    ----------
    scheduler : str
        ``"local:N"`` starts a ``LocalCluster`` of N single-threaded worker
        processes for this run (closed by :meth:`close`); anything else is the
        address of a running scheduler (``dask scheduler`` prints it), e.g.
        ``"tcp://10.0.0.5:8786"``.

    Raises
    ------
    ImportError
        Dask distributed is not installed (``pip install -e ".[cluster]"``).
    """

    def __init__(self, scheduler: str):
        scheduler = check_scheduler(scheduler)
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:
            raise ImportError(
                f"--scheduler {scheduler} needs Dask distributed: pip install 'modboat-verify[cluster]' "
                f"(or pip install 'dask[distributed]'); {exc}") from None
        self._cluster = None
        m = _LOCAL.match(scheduler)
        if m:
            n = int(m.group(1))
            self._cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                         dashboard_address=None, silence_logs=40)
            self._client = Client(self._cluster)
            self.workers = n
        else:
            self._client = Client(scheduler, timeout=30)
            info = self._client.scheduler_info()
            self.workers = max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))
        self.name = f"dask:{scheduler}"

    def imap(self, fn, tasks):
        from distributed import as_completed

        futs = self._client.map(fn, tasks, pure=False)
        index = {f.key: i for i, f in enumerate(futs)}
        try:
            for f in as_completed(futs):
                yield index[f.key], f.result()
        finally:
            self._client.cancel(futs)

    def close(self) -> None:
        try:
            self._client.close()
        finally:
            if self._cluster is not None:
                self._cluster.close()


def make_executor(scheduler: str | None = None, workers: int | None = None) -> Executor:
    """The executor for a ``--scheduler`` / ``--workers`` choice.

    Parameters
    ----------
    scheduler : str or None
        None: local processes (or this process when ``workers == 1``);
        ``"local:N"``: a Dask ``LocalCluster`` of N workers; otherwise a Dask
        scheduler address.
    workers : int or None
        Local worker processes (default the number of CPUs); ignored with a
        scheduler.

    Examples
    --------
    >>> with make_executor(workers=1) as ex:
    ...     ex.map(abs, [-1, 2, -3])
    [1, 2, 3]
    """
    scheduler = check_scheduler(scheduler)
    if scheduler is not None:
        return DaskExecutor(scheduler)
    workers = _check_workers(workers)
    if workers == 1:
        return SerialExecutor()
    return ProcessExecutor(workers)
