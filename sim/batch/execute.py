"""Runs the chunks of a sweep: one chunk in a worker, and the pools that hand chunks out.

A chunk of a vectorised controller (``Controller.vectorised``) is one
batched model (``sim.batch.physics``); any other chunk runs its episodes one
after the other through ``sim.suite.fast_episode`` (bit for bit ``run_episode``);
a bus chunk runs its episodes one after the other through the bus's lean loop
(``sim.batch.bus_runs``).
Chunks go to a local process pool (every core by default) or to the workers
of a dask.distributed scheduler; either way a chunk is one task.
"""

from __future__ import annotations

import logging
import math
import multiprocessing
import signal
from collections.abc import Callable, Iterable, Sequence

from sim.errors import UserError
from sim.analysis.metrics import METRICS
from sim.batch.sweep import Run, code_version

_LOADED_PLUGINS: set[str] = set()  # the --plugin specs this process has imported


def plugin_specs(specs: Iterable[str]) -> tuple[str, ...]:
    """The --plugin specs as a worker elsewhere can load them: a .py file by its absolute path."""
    import pathlib

    return tuple(str(pathlib.Path(spec).resolve()) if spec.endswith(".py") else spec for spec in specs)


def load_plugins(specs: Iterable[str]) -> None:
    """Imports each --plugin once per process (``sim.cli.load_plugin``): the main process before
    the sweep is read, every worker (local process or dask) before its first chunk."""
    from sim import cli

    for spec in specs:
        if spec not in _LOADED_PLUGINS:
            cli.load_plugin(spec)
            _LOADED_PLUGINS.add(spec)


def result_row(run: Run, result) -> dict:
    """One row of the results table: the run's parameters, every metric, status, wall time."""
    row = run.parameters()
    for name in METRICS:
        value = result.metrics.get(name) if result.ok else None
        row[name] = math.nan if value is None else float(value)  # settling NaN + ok: not settled
    row.update(status=result.status, message=result.message, wall_time_s=float(result.wall_time_s),
               code_version=code_version())  # of the code that computed it (a cluster's worker's)
    return row


def _failed_row(run: Run, error: Exception) -> dict:
    from sim.suite.episode import EpisodeResult
    from sim.suite.trace import Trace
    import numpy as np

    empty = Trace(*(np.zeros(0) for _ in range(9)))
    return result_row(run, EpisodeResult(run.controller, run.road, empty, status="failed",
                                         message=f"error: {type(error).__name__}: {error}"))


def run_chunk(chunk: Sequence[Run], plugins: Sequence[str] = ()) -> list[dict]:
    """Runs every run of ``chunk`` and returns their rows, in the chunk's order; ``plugins``
    (``plugin_specs``) are imported first, so that their controllers exist in this worker."""
    logging.getLogger("absl").setLevel(logging.ERROR)
    load_plugins(plugins)
    if chunk[0].design is not None:  # the bus: its lean loop, run by run (sim.batch.bus_runs)
        from sim.batch.bus_runs import run_bus_chunk

        return run_bus_chunk(chunk)
    from sim.batch.eligibility import can_batch
    from sim.batch.physics import run_batched_episodes
    from sim.suite.fast_episode import run_fast_episode

    first = chunk[0]
    if can_batch(first.config, first.controller):
        try:
            results = run_batched_episodes(first.config, [run.config.plant for run in chunk], first.controller,
                                           first.road, first.seed)
        except Exception:  # noqa: BLE001 - the chunk's runs go one by one below, each recorded
            pass
        else:
            return [result_row(run, result) for run, result in zip(chunk, results)]
    rows = []
    for run in chunk:
        try:
            result = run_fast_episode(run.config, run.controller, run.road, run.seed)
        except Exception as error:  # noqa: BLE001 - one broken run is recorded, the sweep goes on
            rows.append(_failed_row(run, error))
            continue
        rows.append(result_row(run, result))
    return rows


# What every local worker imports before its first chunk: preloaded once in the fork server.
_WORKER_MODULES = ["sim.batch.execute", "sim.batch.physics", "sim.batch.bus_batched", "sim.suite.fast_episode"]


def worker_context():
    """The start method of the local workers: forkserver where the platform has it, else spawn.

    Either way no worker is forked from a process holding MuJoCo models or threads. The fork
    server imports ``_WORKER_MODULES`` once and each worker is a fork of it (about a second of
    imports saved per worker); ``start_fork_server`` starts it early, beside the main process's
    own reading of the sweep.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(_WORKER_MODULES)
    return context


def start_fork_server() -> None:
    """Starts the fork server now (its imports then run beside the caller's work); no-op without one."""
    if worker_context().get_start_method() == "forkserver":
        from multiprocessing import forkserver

        forkserver.ensure_running()


def _ignore_interrupt() -> None:
    """Workers leave Ctrl-C to the main process, which stops them and keeps what is written."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_local(chunks: Sequence[Sequence[Run]], workers: int, on_chunk: Callable[[Sequence[Run], list], None],
              plugins: Sequence[str] = ()) -> None:
    """Runs ``chunks`` on ``workers`` local processes (in this process when 1), calling
    ``on_chunk(chunk, rows)`` in this process as each finishes; each worker imports ``plugins``."""
    if not chunks:
        return
    if workers == 1 or len(chunks) == 1:
        for chunk in chunks:
            on_chunk(chunk, run_chunk(chunk, plugins))
        return
    context = worker_context()
    pool = context.Pool(min(workers, len(chunks)), initializer=_ignore_interrupt)
    try:
        items = [(index, chunk, tuple(plugins)) for index, chunk in enumerate(chunks)]
        for index, rows in pool.imap_unordered(_indexed_chunk, items):
            on_chunk(chunks[index], rows)
        pool.close()
    except BaseException:
        pool.terminate()  # unfinished chunks are dropped; finished ones are already on disk
        raise
    finally:
        pool.join()


def _indexed_chunk(item):
    index, chunk, plugins = item
    return index, run_chunk(chunk, plugins)


def run_dask(client, chunks: Sequence[Sequence[Run]], on_chunk: Callable[[Sequence[Run], list], None],
             plugins: Sequence[str] = ()) -> None:
    """Runs ``chunks`` as one task each on the cluster of ``client``; each worker imports ``plugins``
    (a plugin file must be at the same absolute path on the workers, a module importable there)."""
    from distributed import as_completed

    futures = {client.submit(run_chunk, chunk, tuple(plugins), pure=False): chunk for chunk in chunks}
    try:
        for future in as_completed(futures):
            on_chunk(futures[future], future.result())
    except BaseException:
        client.cancel(list(futures))
        raise


def check_controllers(runs: Iterable[Run]) -> None:
    """Builds each distinct controller once, so that bad parameters or weights fail before any work;
    the sections of the controllers that do not run are checked too."""
    from sim.suite.episode import build_controller, check_controller_sections

    runs = list(runs)
    if runs and runs[0].design is not None:
        from sim.batch.bus_runs import check_bus_controllers

        return check_bus_controllers(runs)
    seen = set()
    for run in runs:
        if not seen:
            check_controller_sections(run.config)  # the base config's: the same in every run
        key = (run.controller, repr(run.config.controllers.get(run.controller)), run.config.actuator.force_limit_n)
        if key not in seen:
            seen.add(key)
            build_controller(run.config, run.controller)


def check_roads(runs: Iterable[Run]) -> None:
    """Builds each distinct road once (a CSV road reads and checks its file; an ISO road checks
    its length against the distance driven), so that a bad road fails before any work.

    Raises:
        ConfigError: naming the sweep file and the road.
    """
    import numpy as np

    from sim.errors import ConfigError
    from sim.suite.tasks import ROADS

    runs = list(runs)
    if runs and runs[0].design is not None:
        from sim.batch.bus_runs import check_bus_roads

        return check_bus_roads(runs)
    seen = set()
    for run in runs:
        key = (run.road, run.road_params, run.config.simulation.duration_s)
        if key in seen:
            continue
        seen.add(key)
        try:
            ROADS[run.road](run.config, np.random.RandomState(run.seed))
        except UserError as error:
            raise ConfigError(f"{run.config.source}: roads.{run.road}: {error}") from None
