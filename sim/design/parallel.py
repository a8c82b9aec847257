"""The independent pieces of a design study (a family's search, a front point's MuJoCo runs) on local
processes or on a dask.distributed cluster, their results handed back in the order of the tasks.

Each family is its own Optuna study with its own seeded sampler and its own journal file
(``sim.design.journal``), so where it runs changes nothing it computes: ``--workers 1``, ``--workers N``
and ``--scheduler`` write the same fronts, tables and summary, byte for byte. A local worker appends to
its family's journal in the output folder (a killed study resumes from every trial written); a dask
worker runs its family in a journal of its own temporary folder, seeded with the family's journal as the
output folder held it, and hands the file back, which this process writes (a killed study keeps the
families that came back; the cluster needs no shared file system).

A local worker dies with the study: a thread of its own waits on the main process (a pidfd where Linux
has one, else a poll of its pid) and ends the worker the moment the study ends, killed or not. An orphan
still appending to a journal while a resumed study appends to it too would make two writers of one file
(the fork server's children outlive a killed main process otherwise: measured, they ran on).
"""

from __future__ import annotations

import multiprocessing
import os
import pathlib
import queue as queue_module
import select
import signal
import tempfile
import time
from typing import Callable, Sequence

# What every local worker imports before its first task: loaded once in the fork server.
_PRELOAD = ["sim.design.parallel", "sim.design.search", "sim.design.verify", "sim.suite.fast_episode"]
_POLL_S = 0.1
_ticks = None  # in a worker: where each finished trial is told (a queue to the main process)


def worker_context():
    """forkserver where the platform has it (no worker forked from a process holding MuJoCo models or
    threads), else spawn."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(_PRELOAD)
    return context


def _die_with(pid: int) -> None:
    """Ends this process (``os._exit``) as soon as process ``pid`` (the study's main process) ends."""
    import threading

    def watch():
        try:
            descriptor = os.pidfd_open(pid)  # readable once the process has exited (a zombie included)
        except ProcessLookupError:
            os._exit(1)
        except (AttributeError, OSError):  # no pidfd here: poll
            while True:
                time.sleep(_POLL_S)
                try:
                    os.kill(pid, 0)
                except ProcessLookupError:
                    os._exit(1)
        select.select([descriptor], [], [])
        os._exit(1)

    threading.Thread(target=watch, name="sim.design: end with the study", daemon=True).start()


def _init_worker(ticks, main_pid: int) -> None:
    global _ticks
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the main process's: it stops the pool
    _die_with(main_pid)
    _ticks = ticks


def tick(*_) -> None:
    """One trial done (an Optuna callback): counted by the main process's progress bar."""
    if _ticks is not None:
        _ticks.put(1)


class _Direct:
    """The in-process stand-in for the queue: a tick goes straight to the bar."""

    def __init__(self, on_tick):
        self.on_tick = on_tick

    def put(self, _):
        self.on_tick()


def run_tasks(tasks: Sequence[tuple[Callable, tuple]], workers: int = 1, client=None,
              on_tick: Callable[[], None] | None = None,
              on_done: Callable[[int, object], None] | None = None) -> list:
    """``[function(*args) for function, args in tasks]``, on ``workers`` local processes (in this one when 1)
    or on the cluster of ``client``; ``on_done(index, result)`` runs here as each task ends, ``on_tick()``
    for each ``tick`` a task sends (local only)."""
    global _ticks
    results: list = [None] * len(tasks)

    def done(index, result):
        results[index] = result
        if on_done:
            on_done(index, result)

    if client is not None:
        from distributed import as_completed

        futures = {client.submit(function, *args, pure=False): i for i, (function, args) in enumerate(tasks)}
        try:
            for future in as_completed(futures):
                done(futures[future], future.result())
        except BaseException:
            client.cancel(list(futures))
            raise
        return results
    if workers <= 1 or len(tasks) <= 1:
        previous, _ticks = _ticks, _Direct(on_tick or (lambda: None))
        try:
            for i, (function, args) in enumerate(tasks):
                done(i, function(*args))
        finally:
            _ticks = previous
        return results
    context = worker_context()
    ticks = context.Queue()
    pool = context.Pool(min(workers, len(tasks)), initializer=_init_worker, initargs=(ticks, os.getpid()))
    try:
        pending = {i: pool.apply_async(function, args) for i, (function, args) in enumerate(tasks)}
        while pending:
            _drain(ticks, on_tick, _POLL_S)
            for i in [i for i, handle in pending.items() if handle.ready()]:
                done(i, pending.pop(i).get())
        _drain(ticks, on_tick, 0.0)
        pool.close()
    except BaseException:
        pool.terminate()  # what the workers finished is in their journals already
        raise
    finally:
        pool.join()
    return results


def _drain(ticks, on_tick, wait_s: float) -> None:
    try:
        ticks.get(timeout=wait_s) if wait_s > 0 else ticks.get_nowait()
        while True:
            if on_tick:
                on_tick()
            ticks.get_nowait()
    except queue_module.Empty:
        return


def search_here(study, family: str, journal: str) -> dict:
    """A family's search appending to the journal file ``journal`` (a local worker, or this process)."""
    from sim.design import search

    return search.search_family(study, family, journal, progress=tick)


def search_remote(study, family: str, journal: bytes) -> tuple[dict, bytes]:
    """A family's search on a dask worker: in a journal of its own, begun as ``journal``; (result, the
    journal's bytes after) (module text)."""
    with tempfile.TemporaryDirectory(prefix="sim-design-") as folder:
        path = pathlib.Path(folder) / f"{family}.journal"
        path.write_bytes(journal)
        result = search_here(study, family, str(path))
        return result, path.read_bytes()


def default_workers() -> int:
    return os.cpu_count() or 1
