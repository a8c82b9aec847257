"""Runs the chunks of a sweep: one chunk in a worker, and the pools that hand chunks out.

A chunk of runs that can share a batched model (``sim.batch.eligibility``) is
one batched model (``sim.batch.batched``); any other
chunk runs its episodes one after the other through its vehicle's lean loop
(``sim.suite.fast_episode``: bit for bit ``run_episode``).
A bus run's controller is built from the run's ``design`` config, the sweep's
base config on the nominal bus, and then runs on the run's own (perturbed) bus:
a decoupled controller's parameters never depend on the bus; a model-based
whole-vehicle controller (``full_lqr``'s gain and estimator, the modal skyhooks'
distribution) is designed on the nominal bus, as a controller built for a bus
before it is loaded would be: that is what a robustness test asks of it.
Chunks go to a local process pool (every core by default) or to the workers
of a dask.distributed scheduler; either way a chunk is one task.
"""

from __future__ import annotations

import logging
import multiprocessing
import signal
from collections.abc import Callable, Iterable, Sequence

from sim.batch import rows
from sim.batch.eligibility import ALONE, BATCHED, COMPILED, TAKEN, Fallback
from sim.batch.sweep import Run
from sim.errors import UserError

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


def run_chunk(chunk: Sequence[Run], plugins: Sequence[str] = ()) -> list[dict]:
    """Runs every run of ``chunk`` and returns their rows (``sim.batch.rows``), in the chunk's order;
    ``plugins`` (``plugin_specs``) are imported first, so that their controllers exist in this worker.

    A chunk of runs that share a batched model runs in it; any other chunk, or one whose batched
    model cannot give every result of record (``Fallback``), runs its episodes one after the other
    through the vehicle's lean loop, where an exception fails its run alone (a failed row).
    """
    logging.getLogger("absl").setLevel(logging.ERROR)
    load_plugins(plugins)
    names = rows.metric_names(chunk[0])
    results = _run_batched(chunk)
    if results is not None:
        return [rows.result_row(run, result, names) for run, result in zip(chunk, results)]
    TAKEN[(chunk[0].controller, ALONE)] += len(chunk)
    table = []
    for run in chunk:
        try:
            result = _run_alone(run)
        except Exception as error:  # noqa: BLE001 - one broken run is recorded, the sweep goes on
            table.append(rows.failed_row(run, error, names))
            continue
        table.append(rows.result_row(run, result, names))
    return table


def plan(chunk: Sequence[Run]) -> tuple[str, str]:
    """(loop, reason): the loop the runs of ``chunk`` take (``sim.batch.eligibility``'s COMPILED,
    BATCHED or ALONE) and why, decided by the code that runs them (``_run_batched``, ``batch_reason``,
    ``compiled_loop.law_and_reason``). A batched model that cannot give every result of record at run
    time (``Fallback``: a diverged copy, a MuJoCo warning) still sends its runs alone; no plan foresees that."""
    first = chunk[0]
    reason = _alone_reason(chunk)
    if reason is not None:
        return ALONE, reason
    from controllers.coupled import is_coupled
    from sim.batch import compiled_loop

    if first.design is None:
        from sim.suite.episode import build_controller

        law, reason = compiled_loop.law_and_reason(build_controller(first.config, first.controller))
        if law is None and is_coupled(first.controller):  # heave_copies: compiled only
            return ALONE, f"{first.controller}: a whole-vehicle controller whose law is not compiled ({reason})"
    else:
        from sim.suite.episode import build_bus_controller, build_controller

        # the bus's batched loop runs one vectorised instance over every corner of every copy; a whole-vehicle
        # controller, built for the design bus, runs there compiled only
        coupled = is_coupled(first.controller)
        law, reason = compiled_loop.law_and_reason(
            build_bus_controller(first.design, first.controller, first.vehicle) if coupled
            else build_controller(first.design, first.controller))
        if law is not None and compiled_loop.mujoco_functions() is None:
            law, reason = None, "MuJoCo's C functions of the bus's step not found in the bindings' library"
        if law is None and coupled:  # body_copies: compiled only
            return ALONE, f"{first.controller}: a whole-vehicle controller whose law is not compiled ({reason})"
    return (BATCHED, reason) if law is None else (COMPILED, reason)


def plan_lines(chunks: Sequence[Sequence[Run]]) -> list[str]:
    """One line per (controller, vehicle, loop, reason) of ``chunks``: its runs, their plant groups,
    the loop and why (``plan``); a chunk's plan is decided once per batch key and chunk kind."""
    decided: dict[tuple[str, bool], tuple[str, str]] = {}
    groups: dict[tuple[str, str, str, str], tuple[list[int], dict[str, None]]] = {}
    for chunk in chunks:
        if not chunk:
            continue
        first = chunk[0]
        key = (first.batch_key(), len(chunk) < 2)
        if key not in decided:
            decided[key] = plan(chunk)
        count, plant_groups = groups.setdefault((first.controller, first.vehicle, *decided[key]), ([0], {}))
        count[0] += len(chunk)
        plant_groups.update(dict.fromkeys(run.plant_group for run in chunk))
    lines = []
    for (controller, vehicle, loop, reason), (count, plant_groups) in groups.items():
        named = (f"plant group{'s' * (len(plant_groups) > 1)} {', '.join(plant_groups)}" if len(plant_groups) <= 3
                 else f"{len(plant_groups)} plant groups")
        lines.append(f"  {controller} on {vehicle}, {count[0]} run{'s' * (count[0] != 1)} ({named}): {loop}: {reason}")
    return lines


def _alone_reason(chunk: Sequence[Run]) -> str | None:
    """Why the runs of ``chunk`` cannot share a batched model (``plan``'s ALONE), or None: ``batch_reason``,
    then the vehicle's model (``dofs_reason``, of the first run's model: the copies are the one vehicle)."""
    from sim.batch.eligibility import batch_reason, dofs_reason

    first = chunk[0]
    reason = batch_reason(first.config, first.controller)
    if reason is None and first.design is not None:
        if len(chunk) < 2:
            return "a single bus run (a batched bus model needs two copies or more)"
        if any(run.batch_key() != first.batch_key() for run in chunk):
            return "the runs differ in more than their plant"
    if reason is None:
        from sim.suite import vehicles  # the module, so that a test can give it a model with a free joint

        reason = dofs_reason(vehicles.compile_vehicle(first.config, first.vehicle))
    return reason


def _run_batched(chunk: Sequence[Run]):
    """The chunk's results from one batched model, or None: its runs cannot share one (``plan``), or
    the model cannot give every result of record (``Fallback``: then each run goes alone); whether
    its loop is compiled is ``compiled_loop.law_and_reason``'s, asked by the batched model itself."""
    first = chunk[0]
    if _alone_reason(chunk) is not None:
        return None
    from sim.batch.batched import BatchedEpisodes, run_batched_episodes

    try:
        if first.design is None:  # the quarter bus: the controller built on the first run's config
            return run_batched_episodes(first.config, [run.config.plant for run in chunk], first.controller,
                                        first.road, first.seed)
        return BatchedEpisodes([run.config for run in chunk], first.design, first.controller,
                               [run.road for run in chunk], [run.seed for run in chunk], first.vehicle).run_batched()
    except Fallback:
        return None


def _run_alone(run: Run):
    """The result of ``run`` through its vehicle's lean loop (bit for bit ``run_episode``): on the bus
    with the controller designed on the sweep's nominal bus (``Run.design``)."""
    if run.design is None:
        from sim.suite.fast_episode import run_fast_episode

        return run_fast_episode(run.config, run.controller, run.road, run.seed)
    from sim.suite.episode import build_bus_controller
    from sim.suite.fast_episode import run_fast_bus_episode

    controller = build_bus_controller(run.design, run.controller, run.vehicle)
    return run_fast_bus_episode(run.config, controller, run.road, run.seed, run.vehicle)


# What every local worker imports before its first chunk: preloaded once in the fork server.
_WORKER_MODULES = ["sim.batch.execute", "sim.batch.batched", "sim.batch.heave_copies", "sim.batch.body_copies",
                   "sim.suite.fast_episode"]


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


def _start_worker(shared=None) -> None:
    """Workers leave Ctrl-C to the main process, which stops them and keeps what is written; each
    keeps the batched model ``shared`` (``_shared_model``), so that none compiles it again."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if shared is not None:
        from sim.batch.copies import keep_model

        model, copies, timestep_s, integrator = shared
        keep_model(model, copies, timestep_s, integrator)


def _shared_model(chunks: Sequence[Sequence[Run]]):
    """(model, copies, timestep, integrator) of the quarter bus's batched model of the first chunk that
    runs in one (``plan``), compiled here once for every local worker (1 to 1.5 s each on this machine's
    cores, 1.4 MB pickled; ``copies.batched_model``, whose plants each chunk writes), or None."""
    from sim.batch.copies import batched_model
    from sim.batch.eligibility import can_batch

    tried = set()
    for chunk in chunks:
        first = chunk[0]
        if first.design is not None or len(chunk) < 2 or first.batch_key() in tried:
            continue
        tried.add(first.batch_key())
        if can_batch(first.config, first.controller) and plan(chunk)[0] != ALONE:
            simulation = first.config.simulation
            model = batched_model([run.config.plant for run in chunk], simulation.timestep_s, simulation.integrator)
            return model, len(chunk), simulation.timestep_s, simulation.integrator
    return None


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
    pool = context.Pool(min(workers, len(chunks)), initializer=_start_worker, initargs=(_shared_model(chunks),))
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
    """Builds each distinct controller once, as its runs build it (a bus's on the sweep's nominal bus,
    ``Run.design``), so that bad parameters or weights fail before any work; the sections of the
    controllers that do not run are checked too."""
    from sim.suite.episode import build_controller, check_controller_sections

    seen = set()
    for run in runs:
        design = run.config if run.design is None else run.design
        if not seen:
            check_controller_sections(design)  # the base config's: the same in every run
        key = (run.controller, repr(design.controllers.get(run.controller)), design.actuator.force_limit_n)
        if key in seen:
            continue
        seen.add(key)
        if run.design is None:
            build_controller(run.config, run.controller)
        else:
            from sim.suite.episode import build_bus_controller

            build_bus_controller(run.design, run.controller, run.vehicle)


def check_roads(runs: Iterable[Run]) -> None:
    """Builds each distinct road once (a CSV road reads and checks its file; an ISO road checks
    its length against the distance driven), so that a bad road fails before any work.

    Raises:
        ConfigError: naming the sweep file and the road.
    """
    import numpy as np

    from sim.errors import ConfigError

    seen = set()
    for run in runs:
        key = (run.road, run.road_params, run.config.simulation.duration_s, run.seed)
        if key in seen:
            continue
        seen.add(key)
        try:
            if run.design is None:
                from sim.suite.tasks import ROADS

                ROADS[run.road](run.config, np.random.RandomState(run.seed))
            else:
                from sim.suite.roads import vehicle_road

                vehicle_road(run.design, run.road, run.vehicle, random=run.seed)
        except UserError as error:
            raise ConfigError(f"{run.config.source}: roads.{run.road}: {error}") from None
