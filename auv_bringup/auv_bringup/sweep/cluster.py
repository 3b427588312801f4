"""The Dask side of a sweep: an existing scheduler or a local cluster, the tasks handed
out a window at a time, and each finished task's records handed back as it ends.

The scheduler runs a task again on another worker when the worker that held it is lost
(distributed.scheduler.allowed-failures times at most); the window keeps a few tasks per
worker thread in flight, so that a stop cancels little and a sweep of 100,000 runs is
not 100,000 futures at once.
"""
from __future__ import annotations

import logging
import math
import signal
import time
from collections import deque
from contextlib import contextmanager
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any, Callable, Iterator, Sequence

from .execution import Finished, Task, finished_task

CONNECT_TIMEOUT_S = 20.0
WAKE_S = 0.25            # the longest the loop waits before it looks at a stop or a new worker
TASKS_PER_THREAD = 2     # in flight per worker thread
VERSIONS_OF = ('auv_bringup', 'numpy', 'dask', 'distributed')


class ClusterError(RuntimeError):
    """No cluster to run on (dask missing, a scheduler that does not answer, workers
    without the project), with what to do."""


def _distributed() -> Any:
    try:
        import distributed
    except ImportError as exc:
        raise ClusterError(f'auv-sweep needs dask and distributed ({exc.name} is missing): '
                           'pip install -r requirements.txt, or pip install dask '
                           'distributed') from None
    return distributed


@contextmanager
def connect(scheduler: str | None, workers: int) -> Iterator[Any]:
    """A dask Client of the scheduler at ``scheduler``, or of a local cluster of
    ``workers`` worker processes (one thread each) on this machine's loopback."""
    distributed = _distributed()
    cluster = None
    try:
        if scheduler:
            client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        else:
            # the worker processes start with SIGINT ignored (and keep it so): Ctrl-C on
            # a terminal signals the whole process group, and it is this process that
            # stops the sweep, cancelling their tasks, then the cluster
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                cluster = distributed.LocalCluster(
                    n_workers=workers, threads_per_worker=1, processes=True,
                    host='127.0.0.1', dashboard_address=None, silence_logs=logging.ERROR)
            finally:
                signal.signal(signal.SIGINT, previous)
            client = distributed.Client(cluster)
    except (OSError, TimeoutError, ValueError) as exc:
        where = f'the scheduler at {scheduler}' if scheduler else 'a local cluster'
        raise ClusterError(f'cannot reach {where}: {exc}') from None
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def worker_versions() -> dict[str, str]:
    """The versions a worker runs (called on each worker: it imports the project)."""
    import auv_bringup.sweep.execution  # noqa: F401  (what every task imports)
    return {name: metadata.version(name) for name in VERSIONS_OF}


def check_workers(client: Any) -> list[str]:
    """What differs between each worker's environment and this one (empty: none); a
    worker that cannot import the project is a ClusterError."""
    mine = worker_versions()
    found = client.run(worker_versions, on_error='return')
    notes = []
    for address, theirs in found.items():
        if isinstance(theirs, BaseException):
            raise ClusterError(f'worker {address} cannot run the sweep ({theirs!r}): start '
                               'dask worker from the environment the project is installed '
                               'in, on every machine')
        differ = [f'{k} {theirs[k]} (here {mine[k]})' for k in VERSIONS_OF
                  if theirs.get(k) != mine[k]]
        if differ:
            notes.append(f'worker {address} runs {", ".join(differ)}: its numbers may '
                         'differ from a run here')
    return notes


def threads(client: Any) -> int:
    return sum(client.nthreads().values())


@dataclass
class Outcome:
    """What became of the tasks: how many finished, and why the others did not."""

    finished: int = 0
    failures: list[str] = field(default_factory=list)
    stopped: bool = False
    undone: int = 0             # tasks not finished (failed, cancelled or never sent)


def run_tasks(client: Any, tasks: Sequence[Task], on_finished: Callable[[Finished], None],
              stop: Callable[[], bool], tick: Callable[[], None],
              function: Callable[[Task], Finished] = finished_task) -> Outcome:
    """``function`` of every task on the cluster, at most :data:`TASKS_PER_THREAD` per
    worker thread in flight (two while there is no worker yet); ``on_finished`` gets each
    finished task's result, ``tick`` is called at least every :data:`WAKE_S`, and
    ``stop()`` true cancels what is in flight and returns."""
    distributed = _distributed()
    waiting = deque(tasks)
    in_flight: set[Any] = set()
    out = Outcome()
    window, counted = 2, -math.inf
    while waiting or in_flight:
        if stop():
            client.cancel(list(in_flight))
            out.stopped = True
            break
        if waiting and time.monotonic() - counted > WAKE_S:     # workers come and go
            window = max(2, TASKS_PER_THREAD * threads(client))
            counted = time.monotonic()
        while waiting and len(in_flight) < window:
            in_flight.add(client.submit(function, waiting.popleft(), pure=False))
        try:
            done = distributed.wait(list(in_flight), timeout=WAKE_S,
                                    return_when='FIRST_COMPLETED').done
        except TimeoutError:
            done = set()
        for future in done:
            in_flight.discard(future)
            try:
                result = future.result()        # raises the task's error, if it had one
            except Exception as exc:            # any: the task failed, or its result was lost
                out.failures.append(f'{type(exc).__name__}: {exc}')
            else:
                on_finished(result)
                out.finished += 1
            future.release()
        tick()
    out.undone = len(tasks) - out.finished
    return out


def wait_for_workers(client: Any, stop: Callable[[], bool], note: Callable[[str], None]
                     ) -> bool:
    """Until the cluster has a worker (true) or ``stop()`` (false); says once that it
    waits."""
    said = False
    while True:
        try:
            client.wait_for_workers(1, timeout=WAKE_S)
            return True
        except TimeoutError:
            pass
        if stop():
            return False
        if not said:
            note('the scheduler has no worker yet: waiting for dask worker to join')
            said = True
