"""hinf and h2 per corner on the half and full bus (controllers.decoupled): the simulator runs the sampled
loop their linear form gives, and that loop is stable on every vehicle."""

import numpy as np
import pytest

from sim.analysis import frequency as fr
from sim.config import load_config
from sim.suite.episode import build_vehicle_controller

VEHICLES = ["quarter_bus", "half_bus", "full_bus"]


def _config(vehicle, *extra):
    return load_config(None, [f"run.vehicle={vehicle}", "actuator.force_limit_n=null", *extra])


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("name", ["hinf", "h2"])
def test_the_loop_is_stable_on_every_vehicle(vehicle, name):
    config = _config(vehicle)
    plant = fr.reference_plant(fr.linearise_config(config).vehicle)
    controller = build_vehicle_controller(config, name)
    assert np.max(fr.closed_loop_poles(plant, fr.vehicle_law(controller, plant.vehicle)).real) < 0
    assert fr.sampled_loop_stable(plant, fr.vehicle_law(controller, plant.vehicle, sampled=True))


@pytest.mark.parametrize("vehicle, name", [("half_bus", "hinf"), ("full_bus", "h2")])
def test_the_simulator_runs_the_sampled_loop_on_the_bus(vehicle, name):
    """A 6.8 Hz sine under the left track only, 6 s: the body's accelerations fitted over the last 2 s are
    the sampled loop's to 1e-3 (the controller's step is its sampled linear form, per corner)."""
    from models.bus import CORNERS
    from sim.roads.profiles import SineRoad
    from sim.roads.tracks import LevelRoad, track_road
    from sim.suite.fast_episode import run_fast_bus_episode
    from sim.suite.vehicles import bus_parameters

    config = _config(vehicle, "simulation.duration_s=6")
    params, f, speed = bus_parameters(config), 6.8, 20.0
    road = track_road(CORNERS[vehicle], {"left": SineRoad(0.001, f), "right": LevelRoad()},
                      params.wheelbase_m, speed)
    trace = run_fast_bus_episode(config, name, "step", 0, road_profile=road).trace
    plant = fr.linearise_config(config)
    law = fr.vehicle_law(build_vehicle_controller(config, name), plant.vehicle, sampled=True)
    predicted = fr.track_response(plant, law, [f], fr.tracks(plant.vehicle)["left"], speed)
    window = trace.t >= 4.0
    for column in ("Z_acc", "pitch_acc", "roll_acc")[:len(plant.vehicle.body_dofs)]:
        simulated = fr.sine_fit(trace.t[window], trace[column][window], f) / (-1j * 0.001)
        assert abs(simulated / predicted[column][0] - 1) < 1e-3, column
