"""The names ``sim.batch`` still imports from here; the bus's lean loop is ``sim.suite.fast_episode``'s.

``sim.suite.fast_episode.EpisodeLoop`` is the one lean loop of every vehicle, and the bus's
controllers and results are ``sim.suite.episode``'s. ``sim/batch/`` (bus_runs, bus_batched) imports
them from this module; delete it when those imports move.
"""

from sim.suite.episode import (BusEpisodeResult, attach_bus_metrics,  # noqa: F401
                               build_bus_controller)
from sim.suite.fast_episode import run_fast_bus_episode  # noqa: F401
