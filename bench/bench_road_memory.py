"""Peak memory per profile node while an ISO road is made, the figures of ``sim.limits``
(``ROAD_POINT_BYTES``, ``TWO_TRACK_POINT_BYTES``) that refuse a road too long before it is made.

    python bench/bench_road_memory.py [--length-m 20000]

Prints, for each vehicle, tracemalloc's peak while its road builder makes a ``--length-m`` road
(1 cm grid) and that peak per node. Not a speed benchmark: it prints figures, no timings.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import tracemalloc

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--length-m", type=float, default=20000.0)
    length_m = parser.parse_args().length_m

    import numpy as np

    from sim.config import load_config
    from sim.suite.roads import vehicle_road
    from sim.suite.roads import iso_road

    print("| vehicle | road m | peak MiB | bytes per node |")
    print("|---|---:|---:|---:|")
    for vehicle in ("quarter_bus", "half_bus", "full_bus"):
        config = load_config(None, [f"run.vehicle={vehicle}", "run.road=iso", f"roads.iso.length_m={length_m!r}",
                                    "simulation.duration_s=0.5"])
        tracemalloc.start()
        if vehicle == "quarter_bus":
            iso_road(config, np.random.RandomState(0))
        else:
            vehicle_road(config, "iso", random=0)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        print(f"| {vehicle} | {length_m:g} | {peak / 2**20:.0f} | {peak / (length_m / 0.01):.0f} |")


if __name__ == "__main__":
    main()
