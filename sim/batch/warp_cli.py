"""``python -m sim.batch SWEEP --backend warp``: the checks before any work, the plan and the chunk loop.

Everything the Warp loop cannot run is refused in one line before the first chunk: the
package missing (the ``warp`` extra), a controller whose law is not one of
``sim.batch.warp_kernels``' (on the bus: the law of the sweep's design, per corner), a plant or
option the batched copies do not build (``batch_reason``), a model MuJoCo Warp refuses, and a chunk whose memory
estimate (``warp_backend.bytes_per_world`` per copy) exceeds what the device has free.
The chunks run one after the other in this process, each on the whole device.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable, Sequence

from sim.batch.sweep import Sweep, short_digest
from sim.errors import UserError

OTHER = "use --backend c (the default), which runs every controller and vehicle"


@dataclasses.dataclass(frozen=True)
class WarpSweep(Sweep):
    """A sweep whose results are the Warp loop's: its id differs from the C loop's, so that one
    output folder never holds the two backends' chunks mixed (``results.prepare``)."""

    @property
    def sweep_id(self) -> str:
        return short_digest([[run.run_id for run in self.runs], "backend warp"])


def as_warp(sweep: Sweep) -> WarpSweep:
    return WarpSweep(sweep.source, sweep.runs, sweep.swept_parameters)


def check_options(workers, scheduler) -> None:
    """The package is installed (else the one line of the ``warp`` extra) and no option of the C
    backend's workers is given."""
    from sim.batch.warp_backend import require_warp

    if scheduler is not None or workers is not None:
        raise UserError(f"--backend warp runs its chunks on one device in this process: "
                        f"{'--scheduler' if scheduler is not None else '--workers'} does not apply")
    require_warp()


def check(sweep: Sweep, chunk_lengths: Sequence[int]) -> str:
    """Refuses (``UserError``, one line) what the Warp loop cannot run; returns the device's name."""
    from controllers.coupled import is_coupled
    from sim.batch import compiled_loop
    from sim.batch.eligibility import batch_reason
    from sim.batch.warp_backend import WARP_LAWS, require_warp
    from sim.suite.episode import build_bus_controller, build_controller

    wp, _ = require_warp()
    seen: dict[str, None] = {}
    for run in sweep.runs:
        key = run.batch_key()
        if key in seen:
            continue
        seen[key] = None
        where = f"--backend warp: {run.controller} on {run.vehicle}"
        reason = batch_reason(run.config, run.controller)
        if reason is not None:
            raise UserError(f"{where}: {reason}; {OTHER}")
        if run.design is None:
            controller = build_controller(run.config, run.controller)
        else:  # the bus's controller, of the sweep's design: a whole-vehicle one built for the bus (execute.plan)
            controller = (build_bus_controller(run.design, run.controller, run.vehicle) if is_coupled(run.controller)
                          else build_controller(run.design, run.controller))
        law, reason = compiled_loop.law_and_reason(controller)
        if law is not None and law[0] not in WARP_LAWS:
            kind = {compiled_loop.SEMI_ACTIVE: "a semi-active one", compiled_loop.NN: "the nn's",
                    compiled_loop.NN_COUPLED: "nn_coupled's network"}.get(law[0], "a linear state-space one")
            law, reason = None, f"its law ({kind}) has no Warp kernel"
        if law is None:
            raise UserError(f"{where}: {reason}; the warp loop runs passive, the PID family and the "
                            f"sky/ground dampers; {OTHER}")
    device = wp.get_device()
    _check_models_and_memory(sweep, max(chunk_lengths, default=0), device)
    return str(device)


def _check_models_and_memory(sweep: Sweep, copies: int, device) -> None:
    """MuJoCo Warp takes each distinct time base, and ``copies`` worlds fit the device's free memory."""
    from sim.batch import warp_backend
    from sim.batch.eligibility import dofs_reason

    _, mjw = warp_backend.require_warp()
    largest = (0, 0)
    bases = {(run.vehicle, run.config.simulation.timestep_s, run.config.simulation.integrator,
              run.config.simulation.duration_s, run.config.simulation.control_period_s): run for run in sweep.runs}
    for run in bases.values():
        simulation = run.config.simulation
        steps = round(simulation.duration_s / simulation.control_period_s)
        try:
            host, per_copy = _host_and_bytes(run, steps)
            mjw.put_model(host)
        except (NotImplementedError, ValueError) as error:
            raise UserError(f"--backend warp: {run.vehicle}, integrator {simulation.integrator}: MuJoCo Warp refuses "
                            f"the model ({' '.join(str(error).split())}); {OTHER}") from None
        if dofs_reason(host) is not None:  # the kernels read qvel at qpos's addresses, as the C loops do
            raise UserError(f"--backend warp: {run.vehicle}: {dofs_reason(host)}; {OTHER}")
        largest = max(largest, per_copy, key=sum)
    on_device, on_host = largest
    # (bytes per copy, bytes free) of the device and the host; Warp's CPU device is the host's memory
    needs = [(on_device, free_memory(device)), (on_host, host_memory())] if device.is_cuda else \
        [(on_device + on_host, host_memory())]
    for per_copy, free in needs:
        if per_copy * copies > free:
            where = f"{device}" if device.is_cuda and per_copy == on_device else "the host"
            raise UserError(f"--backend warp: a chunk of {copies} copies needs about {per_copy * copies / 2**30:.1f} "
                            f"GiB ({per_copy / 2**20:.2f} MiB per copy), {where} has {free / 2**30:.1f} GiB free; "
                            "lower --chunk-size")


def _host_and_bytes(run, steps: int):
    """(the model MuJoCo Warp loads for ``run``'s vehicle, its (device, host) bytes per copy)."""
    from sim.batch import warp_backend, warp_body

    if run.design is None:
        host = warp_backend.plant_model(run.config.plant, run.config.simulation.timestep_s,
                                        run.config.simulation.integrator)
        return host, warp_backend.bytes_per_world(host, steps)
    from sim.suite.trace import bus_columns

    env = warp_body.load_envs([run.config], [run.road], [run.seed], run.vehicle)[0]
    host = warp_body.host_model(env)
    corners = env.physics.layout.corners
    return host, warp_body.bytes_per_world(host, len(corners), len(bus_columns(corners)), steps)


def free_memory(device) -> int:
    """Bytes free on a CUDA ``device``."""
    return int(device.free_memory)


def host_memory() -> int:
    """The host's available memory, bytes (/proc/meminfo's MemAvailable)."""
    try:
        with open("/proc/meminfo") as meminfo:
            fields = dict(line.split(":", 1) for line in meminfo)
        return int(fields["MemAvailable"].split()[0]) * 1024
    except (OSError, KeyError, ValueError):
        import os

        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def plan_lines(chunks: Sequence[Sequence], device: str) -> list[str]:
    """One line per controller: its runs and the loop (the Warp loop on ``device``)."""
    from sim.batch.warp_loop import WARP

    counts: dict[tuple[str, str], int] = {}
    for chunk in chunks:
        if chunk:
            key = (chunk[0].controller, chunk[0].vehicle)
            counts[key] = counts.get(key, 0) + len(chunk)
    return [f"  {controller} on {vehicle}, {count} run{'s' * (count != 1)}: {WARP} on {device}"
            for (controller, vehicle), count in counts.items()]


def run_chunks(chunks: Sequence[Sequence], on_chunk: Callable[[Sequence, list], None]) -> None:
    """Runs each chunk through ``warp_loop.run`` and hands its rows to ``on_chunk``, in order."""
    import logging

    from sim.batch import rows, warp_body_loop, warp_loop

    logging.getLogger("absl").setLevel(logging.ERROR)
    for chunk in chunks:
        first = chunk[0]
        names = rows.metric_names(first)
        if first.design is None:  # the quarter bus: one road and seed a chunk, the plants differ
            results = warp_loop.run(first.config, [run.config.plant for run in chunk], first.controller, first.road,
                                    first.seed)
        else:  # the half and full bus: each copy its bus, road and seed, the controller the design's
            results = warp_body_loop.run([run.config for run in chunk], first.design, first.controller,
                                         [run.road for run in chunk], [run.seed for run in chunk], first.vehicle)
        on_chunk(chunk, [rows.result_row(run, result, names) for run, result in zip(chunk, results)])
        sys.stderr.flush()
