"""A controller's ``weights`` given per vehicle: ``{quarter_bus: FILE, half_bus: FILE, full_bus: FILE}``.

A learnt controller's weights fit the vehicle they were trained on (``python -m sim.train
--vehicle V``), so ``configs/default.yaml`` names one file per vehicle. The config keeps the
entry of ``run.vehicle`` only, resolved when it is read: a run's written config holds one file,
as it did before there was a file per vehicle, and a ``--set controllers.nn.weights=FILE`` (one
file, or null) still means that file on every vehicle.
"""

from collections.abc import Mapping
from typing import Any

from sim.config.run import VEHICLE_NAMES
from sim.errors import ConfigError

WEIGHTS_KEY = "weights"


def resolve_vehicle_weights(controllers: Mapping[str, Mapping[str, Any]], vehicle: str,
                            source: str) -> dict[str, Mapping[str, Any]]:
    """``controllers`` with each ``<name>.weights`` that is a mapping by vehicle replaced by ``vehicle``'s entry.

    Raises:
        ConfigError: the mapping has a key that is not a vehicle, or no entry for ``vehicle``.
    """
    resolved = dict(controllers)
    for name, params in controllers.items():
        if not isinstance(params, Mapping) or not isinstance(params.get(WEIGHTS_KEY), Mapping):
            continue
        by_vehicle = params[WEIGHTS_KEY]
        key = f"controllers.{name}.{WEIGHTS_KEY}"
        unknown = [str(k) for k in by_vehicle if k not in VEHICLE_NAMES]
        if unknown:
            raise ConfigError(f"{source}: {key}.{unknown[0]}: not a vehicle; a weights file per vehicle is keyed "
                              f"by {', '.join(VEHICLE_NAMES)} (or give one file for every vehicle)")
        if vehicle not in by_vehicle:
            raise ConfigError(f"{source}: {key}: no file for run.vehicle {vehicle} (it has "
                              f"{', '.join(map(str, by_vehicle)) or 'none'}); add {key}.{vehicle}, or give one file")
        resolved[name] = {**params, WEIGHTS_KEY: by_vehicle[vehicle]}
    return resolved
