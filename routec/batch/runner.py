"""Run a batch's tasks: in this process when there is one worker, on Dask otherwise.

One worker means no Dask at all (not even imported): the command behaves exactly as a plain loop,
and the user's Ctrl-C reaches the running solve, which reports its best route (that run is then not
recorded — it did not run to its limit). ``--workers N`` starts a ``distributed.LocalCluster`` with
N processes of one thread each (solvers hold the GIL and are not thread-safe); ``--scheduler
ADDRESS`` connects to an existing Dask scheduler instead (dask-jobqueue on Slurm/PBS, Dask on
Kubernetes, ``dask scheduler`` + ``dask worker`` by hand). Dask, not routec, schedules: a worker
that dies has its task run again on another (up to ``distributed.scheduler.allowed-failures``
times, then the task counts as a failure and no row is written, so ``--resume`` retries it).
Results reach ``on_result`` in this process, one at a time, as they complete.
"""

from __future__ import annotations

import contextlib
import logging
import signal
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from .progress import NullProgress
from .tasks import PROOF, Task, TaskResult, execute

#: Seconds to wait for an existing scheduler to answer before giving up.
CONNECT_TIMEOUT_S = 30
#: Tasks on instances of at most this many nodes are chunked on Dask (``_chunks``), at most this many a chunk.
TINY_NODES, MAX_CHUNK = 12, 32


@dataclass
class Failure:
    key: str
    label: str
    message: str


@dataclass
class Outcome:
    """What happened to the tasks that were run (their rows went to ``on_result``)."""

    completed: int = 0
    failures: list[Failure] = field(default_factory=list)


class BatchInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped the batch; the rows delivered so far are kept (``outcome`` says how many)."""

    def __init__(self, outcome: Outcome):
        super().__init__("interrupted")
        self.outcome = outcome


def run_tasks(
    tasks: Iterable[Task],
    instances: dict,
    on_result: Callable[[TaskResult], None],
    *,
    workers: int = 1,
    scheduler: str | None = None,
    progress: NullProgress | None = None,
) -> Outcome:
    """Run ``tasks`` (``instances`` maps each task's file to its Instance); deliver each result once."""
    tasks = list(tasks)
    progress = progress or NullProgress()
    if not tasks:  # nothing left (a resumed batch): no cluster to start
        return Outcome()
    if scheduler is None and workers <= 1:
        return _run_here(tasks, instances, on_result, progress)
    return _run_on_dask(tasks, instances, on_result, progress, workers, scheduler)


def _deliver(outcome: Outcome, progress: NullProgress, task: Task, result: TaskResult,
             on_result: Callable[[TaskResult], None]) -> None:
    on_result(result)
    outcome.completed += 1
    if result.failed:
        outcome.failures.append(Failure(task.key, task.describe(), str(result.row.get("note", ""))))
    progress.finished(task.describe(), failed=result.failed)


def _run_here(tasks: list[Task], instances: dict, on_result, progress: NullProgress) -> Outcome:
    from routec.compiler.interrupt import interruptible

    outcome = Outcome()
    progress.start(len(tasks))
    try:
        # One scope for the whole loop: a Ctrl-C between two solves is recorded, not raised mid-row.
        with interruptible() as ctrl_c:
            for task in tasks:
                if ctrl_c.signalled:
                    raise KeyboardInterrupt
                progress.running(task.describe())
                try:
                    result = execute(task, instances[task.file])
                except KeyboardInterrupt:
                    raise
                except Exception as e:  # a bug in a backend or in routec: count it, keep going
                    outcome.failures.append(Failure(task.key, task.describe(), f"{type(e).__name__}: {e}"))
                    progress.finished(task.describe(), failed=True)
                    continue
                if result.interrupted:  # that run did not run to its limit
                    raise KeyboardInterrupt
                # A Ctrl-C after the solve (verifying, writing) leaves the row whole: kept, then stop.
                _deliver(outcome, progress, task, result, on_result)
            if ctrl_c.signalled:
                raise KeyboardInterrupt
    except KeyboardInterrupt:
        raise BatchInterrupted(outcome) from None
    finally:
        progress.close()
    return outcome


def execute_chunk(tasks: list[Task], instances: dict) -> list[TaskResult]:
    """Several tasks in one Dask task, one after another (see ``_chunks``).

    A Dask worker is one thread beside other workers on the same cores, so its solvers get one
    thread each (compiler/threads.py) unless the worker's environment sets ROUTEC_SOLVER_THREADS.
    """
    from routec.compiler.threads import default_solver_threads

    with default_solver_threads(1):
        return [execute(task, instances[task.file]) for task in tasks]


def _chunks(tasks: list[Task], instances: dict, workers: int) -> list[list[Task]]:
    """Tasks grouped for Dask: tasks on tiny instances in chunks, every other task alone.

    A solve of a 3–12-node instance takes milliseconds, less than Dask's own cost per task, so a
    campaign of thousands of them runs in chunks (still ≥ 50 per worker, for balance and for a
    fine-grained progress bar). A chunk is the unit Dask reruns when a worker dies, and its rows
    are delivered together, so each row is still written exactly once.
    """
    size = max(1, min(MAX_CHUNK, len(tasks) // (workers * 50)))
    out: list[list[Task]] = []
    current: list[Task] = []
    for task in tasks:
        if size == 1 or instances[task.file].n > TINY_NODES:
            out.append([task])
            continue
        current.append(task)
        if len(current) == size:
            out.append(current)
            current = []
    if current:
        out.append(current)
    return out


def _same(value):
    """The identity, as a task: how an instance enters the graph (see ``_run_on_dask``)."""
    return value


@contextlib.contextmanager
def _sigint_as(handler):
    """SIGINT handled by ``handler`` inside the block (main thread only: signals reach no other).

    Two uses. ``SIG_IGN`` while worker processes start: they inherit it (Python then installs no
    handler of its own), so a terminal's Ctrl-C, which reaches the whole process group, is acted on
    by this process alone (cancel, keep the rows, close the cluster) instead of every worker dying
    with a traceback. ``default_int_handler`` in the result loop: Ctrl-C raises KeyboardInterrupt
    there also when this process started with SIGINT ignored (a background job), as the in-process
    batch stops on it then too (compiler/interrupt.py).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _run_on_dask(tasks: list[Task], instances: dict, on_result, progress: NullProgress,
                 workers: int, scheduler: str | None) -> Outcome:
    from routec.compiler.errors import BackendUnavailable

    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise BackendUnavailable("--workers N (N > 1) and --scheduler run on Dask, which is not installed: "
                                 "pip install 'routec[dask]'") from None
    outcome = Outcome()
    cluster = None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as e:
            raise BackendUnavailable(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
    else:
        # No dashboard; the scheduler's small HTTP server (health, metrics) on a free loopback port,
        # so that two batches at once do not fight over 8787. Logs only at CRITICAL: on Ctrl-C a
        # worker's heartbeat can meet the closing scheduler and log an ERROR with its traceback
        # (seen on a loaded machine); a run's own failures come back through its future anyway.
        with _sigint_as(signal.SIG_IGN):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=None, silence_logs=logging.CRITICAL,
                                   scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"})
        client = Client(cluster)
    pending = as_completed(with_results=True, raise_errors=False)
    try:
        # Each instance travels once per file as a tiny task of its own, not with `scatter`: data
        # scattered to a worker that dies is gone, while a task's input stays in the graph, so
        # Dask can recompute it on another worker — a killed worker loses nothing.
        shipped = {f: client.submit(_same, instances[f], key=f"routec-instance-{f}", pure=False)
                   for f in sorted({t.file for t in tasks})}
        by_key = {}
        count = max(1, len(client.scheduler_info().get("workers", {})))
        for chunk in _chunks(tasks, instances, count):
            # Proofs first: a bench's table needs them, and they are the longest solves.
            fut = client.submit(execute_chunk, chunk, {t.file: shipped[t.file] for t in chunk},
                                key=f"routec-{chunk[0].key}+{len(chunk)}", pure=False,
                                priority=1 if chunk[0].kind == PROOF else 0)
            by_key[fut.key] = chunk
            pending.add(fut)
        del fut, shipped  # from here on only `pending` holds them: a delivered result is forgotten
        progress.start(len(tasks))
        progress.running(f"on {count} Dask worker{'s' if count != 1 else ''}")
        with _sigint_as(signal.default_int_handler):
            for fut, results in pending:
                chunk = by_key.pop(fut.key)
                if fut.status == "finished":
                    for task, result in zip(chunk, results):
                        _deliver(outcome, progress, task, result, on_result)
                elif fut.status != "cancelled":
                    for task in chunk:
                        outcome.failures.append(Failure(task.key, task.describe(), f"{type(results).__name__}: {results}"))
                        progress.finished(task.describe(), failed=True)
                del fut, results
    except KeyboardInterrupt:
        client.cancel(list(pending.futures), force=True)
        raise BatchInterrupted(outcome) from None
    finally:
        progress.close()
        client.close()
        if cluster is not None:
            cluster.close()
    return outcome
