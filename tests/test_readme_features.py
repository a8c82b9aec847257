"""README's table "What each vehicle has": its counts and lists are what the code runs."""

import pathlib
import re

import pytest

from sim.benchmark import controllers_of
from sim.config import VEHICLE_NAMES, VEHICLE_ROADS, load_config
from sim.suite.episode import controller_names

README = (pathlib.Path(__file__).resolve().parents[1] / "README.md").read_text()


def _row(feature: str) -> dict[str, str]:
    """{vehicle: cell} of the table's row whose first cell starts with ``feature``."""
    table = README.split("## What each vehicle has", 1)[1].split("\n## ", 1)[0]
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[0].startswith(feature):
            found = dict(zip(VEHICLE_NAMES, cells[1:]))
            # "the same as the half bus", "the same 22", "yes (as the half bus)": the half bus's cell
            return {v: found["half_bus"] if "the same" in c or "as the half bus" in c else c for v, c in found.items()}
    raise AssertionError(f"README's vehicle table has no row {feature!r}")


@pytest.mark.parametrize("vehicle", VEHICLE_NAMES)
def test_roads_row_lists_the_vehicles_roads(vehicle):
    cell = re.sub(r" \([^)]*\)", "", _row("roads")[vehicle])  # "kerb (left)" -> "kerb"
    listed = [r.split()[-1] for r in cell.split(", ")]  # "two-track iso" -> "iso"
    assert listed == list(VEHICLE_ROADS[vehicle])


@pytest.mark.parametrize("vehicle", VEHICLE_NAMES)
def test_controller_count_is_what_ctrl_all_runs(vehicle):
    config = load_config(None, [f"run.vehicle={vehicle}", "run.controller=all",
                                f"run.road={VEHICLE_ROADS[vehicle][0]}"])
    count = int(re.match(r"(\d+)", _row("controllers in")[vehicle]).group(1))
    assert count == len(controller_names(config))


@pytest.mark.parametrize("vehicle", VEHICLE_NAMES)
def test_benchmark_counts_are_its_controller_lists(vehicle):
    count = int(re.match(r"(\d+)", _row("`sim.benchmark`")[vehicle]).group(1))
    assert count == len(controllers_of(vehicle))


@pytest.mark.parametrize("vehicle", VEHICLE_NAMES)
def test_frequency_row_names_the_tracks_sim_frequency_drives(vehicle):
    from sim.analysis.frequency import tracks
    from sim.suite.vehicles import vehicle_of

    cell = _row("frequency response")[vehicle]
    assert cell.startswith("yes")
    if vehicle != "quarter_bus":
        found = tracks(vehicle_of(load_config(None, [f"run.vehicle={vehicle}"])))
        for track in ("left", "right"):
            assert (track in cell) == (track in found), (vehicle, track)
        assert ("roll" in cell) == (vehicle == "full_bus")


def test_stationary_row_lists_the_whole_vehicle_controllers_with_exact_values():
    from controllers.coupled import COUPLED
    from sim.analysis.frequency import NotLinearError
    from sim.analysis.stationary import linear_controller

    cell = _row("exact stationary statistics")["full_bus"]
    config = load_config(None, ["run.vehicle=full_bus"])
    for name in COUPLED:
        try:
            linear_controller(config, name)
            linear = True
        except NotLinearError:
            linear = False
        assert (name in cell) == linear, name


@pytest.mark.parametrize("vehicle", VEHICLE_NAMES)
def test_gymnasium_row_counts_the_registered_ids(vehicle):
    pytest.importorskip("gymnasium")
    import sim.envs

    count = int(re.match(r"(\d+)", _row("Gymnasium ids")[vehicle].removeprefix("the same ")).group(1))
    assert count == len(sim.envs.VEHICLE_ENV_IDS[vehicle])


@pytest.mark.parametrize("vehicle", VEHICLE_NAMES)
def test_compare_row_says_every_vehicle_has_it(vehicle):
    # tests/test_compare_vehicles.py runs sim.compare --vehicle on each bus
    assert _row("`sim.compare`")[vehicle].startswith("yes")


@pytest.mark.parametrize("vehicle", VEHICLE_NAMES)
def test_training_row_lists_the_networks_trained_on_the_vehicle(vehicle):
    from controllers import recurrent_hybrid as rh
    from sim.config import resolve_path

    cell = _row("training (`sim.train`)")[vehicle]
    listed = [name.strip() for name in cell.split(";")[0].split(" (")[0].split(",")]
    config = load_config(None, [f"run.vehicle={vehicle}"])
    for name in ("nn", "nn_coupled"):
        trained = rh.load_weights(resolve_path(config.controllers[name]["weights"]))["training"]
        on_it = trained.get("vehicle", "quarter_bus") == vehicle and trained.get("controller", "nn") == name
        assert (name in listed) == on_it, (name, cell)
