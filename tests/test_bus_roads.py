"""Roads for a vehicle (sim.roads.tracks, the bus tasks' roads): delay, tracks, exact rates, CSV tracks."""

import numpy as np
import pytest

from models.bus import CORNERS
from sim.config import RIG_ROAD_NAMES, load_config
from sim.errors import UserError
from sim.roads.base import BumpRoad, StepRoad
from sim.roads.tracks import DelayedRoad, LevelRoad, VehicleRoad, csv_tracks, rig_road, track_road
from sim.suite import roads as quarter_tasks
from sim.suite.roads import TRACK_ROADS as ROADS
from sim.suite.roads import vehicle_road

CONFIG = load_config()
WHEELBASE_M = CONFIG.bus.wheelbase_m
TIMES = np.linspace(0.0, 3.0, 3001)
BUS_CASES = [(v, t) for v in CORNERS for t in ROADS]
NOT_RIG = [c for c in BUS_CASES if c[1] != "rig"]


def _ids(cases):
    return [f"{v}-{t}" for v, t in cases]


def _speed(task: str) -> float:
    return {"step": CONFIG.roads.step.speed_m_s, "bump": CONFIG.roads.bump.speed_m_s, "bumps": CONFIG.roads.bumps.speed_m_s,
            "pothole": CONFIG.roads.pothole.speed_m_s, "kerb": CONFIG.roads.kerb.speed_m_s,
            "iso": CONFIG.roads.iso.speed_m_s, "csv": CONFIG.roads.csv.speed_m_s, "sine": CONFIG.roads.sine.speed_m_s,
            "chirp": CONFIG.roads.chirp.speed_m_s}[task]


@pytest.mark.parametrize("vehicle, task", NOT_RIG, ids=_ids(NOT_RIG))
def test_rear_wheels_meet_the_front_road_wheelbase_over_speed_later(vehicle, task):
    road = vehicle_road(CONFIG, task, vehicle, 0)
    delay = WHEELBASE_M / _speed(task)
    for front, rear in (("fl", "rl"), ("fr", "rr")):
        if front not in CORNERS[vehicle]:
            continue
        late = TIMES + delay
        front_road, rear_road = road.corner(front), road.corner(rear)
        assert [rear_road.at(t) for t in late] == [front_road.at(t - delay) for t in late]
        np.testing.assert_allclose(rear_road.height(late), front_road.height(TIMES), rtol=1e-9, atol=1e-15)
        before = TIMES[TIMES < delay - 1e-9]
        assert [rear_road.at(t) for t in before] == [(0.0, 0.0)] * len(before)
        # at the arrival (to a summed clock's rounding) the right limit: the sine's and the chirp's rate
        assert rear_road.at(delay) == rear_road.at(delay - 1e-12) == front_road.at(0.0)


@pytest.mark.parametrize("vehicle, task", BUS_CASES, ids=_ids(BUS_CASES))
def test_every_road_starts_level_and_at_equals_the_array_form(vehicle, task):
    road = vehicle_road(CONFIG, task, vehicle, 0)
    assert road.corners == CORNERS[vehicle] and road.height_m > 0
    heights, rates = road.at(0.0)
    if task != "rig":  # the rig carries a quarter-bus road, which may start anywhere (a sine at 0 rises)
        np.testing.assert_array_equal(heights, 0.0)
    table_h, table_r = road.height(TIMES), road.rate(TIMES)
    assert table_h.shape == (len(TIMES), len(road.corners))
    pairs = [road.at(t) for t in TIMES[::97]]
    np.testing.assert_allclose(np.array([p[0] for p in pairs]), table_h[::97], rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.array([p[1] for p in pairs]), table_r[::97], rtol=0, atol=1e-12)


@pytest.mark.parametrize("vehicle, task", BUS_CASES, ids=_ids(BUS_CASES))
def test_rates_are_the_exact_derivative_of_the_heights(vehicle, task):
    road = vehicle_road(CONFIG, task, vehicle, 0)
    h = 1e-6
    t = TIMES[1:-1:7] + 1.2345e-4  # away from the knots of the profiles
    central = (road.height(t + h) - road.height(t - h)) / (2 * h)
    scale = max(np.abs(road.rate(t)).max(), 1e-3)
    np.testing.assert_allclose(road.rate(t), central, rtol=0, atol=1e-5 * scale)


def test_bump_crosses_the_whole_width_and_the_pothole_is_under_the_left_track_only():
    bump = vehicle_road(CONFIG, "bump", "full_bus")
    np.testing.assert_array_equal(bump.height(TIMES)[:, 0], bump.height(TIMES)[:, 1])  # fl == fr
    pothole = vehicle_road(CONFIG, "pothole", "full_bus")
    heights = pothole.height(TIMES)
    left, right = [CORNERS["full_bus"].index(c) for c in ("fl", "rl")], [CORNERS["full_bus"].index(c) for c in ("fr", "rr")]
    np.testing.assert_array_equal(heights[:, right], 0.0)
    assert heights[:, left].min() == pytest.approx(-CONFIG.roads.pothole.depth_m, rel=1e-6)
    assert heights[:, left].max() == 0.0 and pothole.height_m == CONFIG.roads.pothole.depth_m


@pytest.mark.parametrize("vehicle", ["half_bus", "full_bus"])
def test_the_bus_bumps_are_the_quarter_bus_sequence_under_every_front_wheel(vehicle):
    config = load_config(None, ["roads.bumps.count=4", "roads.bumps.spacing_m=5.0", "roads.bumps.height_m=0.03"])
    road = vehicle_road(config, "bumps", vehicle, 0)
    quarter = quarter_tasks.ROADS["bumps"](config, np.random.RandomState(0))
    times = np.linspace(0.0, 4.0, 4001)
    for corner in ("fl", "fr"):
        if corner in CORNERS[vehicle]:
            np.testing.assert_array_equal(road.corner(corner).height(times), quarter.height(times))
    # four humps of 3 cm, 5 m apart at 10 m/s, the first at 2 m: each front wheel is on a hump from
    # 0.2 + 0.5 k s for 0.1 s (1 m at 10 m/s)
    front = road.corner("fl").height(times)
    assert front.max() == pytest.approx(0.03, rel=1e-6) and road.height_m == pytest.approx(0.03)
    for k in range(4):
        on = (times > 0.2 + 0.5 * k) & (times < 0.3 + 0.5 * k)
        assert front[on].max() == pytest.approx(0.03, rel=1e-3)
    assert np.all(front[(times > 1.8)] == 0.0)


@pytest.mark.parametrize("side", ["left", "right"])
def test_kerb_is_a_one_sided_bump(side):
    config = load_config(None, [f"roads.kerb.side={side}"])
    road = vehicle_road(config, "kerb", "full_bus")
    heights = road.height(np.linspace(0, 6, 6001))
    on, off = ("fl", "rl"), ("fr", "rr")
    if side == "right":
        on, off = off, on
    index = CORNERS["full_bus"].index
    assert heights[:, [index(c) for c in on]].max() == pytest.approx(config.roads.kerb.height_m, rel=1e-6)
    np.testing.assert_array_equal(heights[:, [index(c) for c in off]], 0.0)


def test_half_bus_kerb_on_the_right_is_refused():
    config = load_config(None, ["roads.kerb.side=right"])
    with pytest.raises(UserError, match=r"roads.kerb.side: 'right' must be left for the half_bus"):
        vehicle_road(config, "kerb", "half_bus")


@pytest.mark.parametrize("name", RIG_ROAD_NAMES)
def test_rig_puts_the_quarter_bus_road_under_every_wheel_at_once(name):
    config = load_config(None, [f"roads.rig.road={name}"])
    rig = vehicle_road(config, "rig", "full_bus", 7)
    quarter = quarter_tasks.ROADS[name](config, np.random.RandomState(7))
    for t in TIMES[::50]:
        heights, rates = rig.at(t)
        expected = quarter.at(t)
        assert heights.tolist() == [expected[0]] * 4 and rates.tolist() == [expected[1]] * 4
    assert rig.height_m == quarter.height_m


def test_full_bus_csv_reads_a_column_per_track_and_its_left_track_is_the_quarter_bus_profile():
    road = vehicle_road(CONFIG, "csv", "full_bus")
    quarter = quarter_tasks.ROADS["csv"](CONFIG, None)  # configs/roads/example_profile.csv, the left column
    assert [road.corner("fl").at(t) for t in TIMES] == [quarter.at(t) for t in TIMES]
    assert not np.array_equal(road.height(TIMES)[:, 0], road.height(TIMES)[:, 1])  # fl and fr differ


def test_half_bus_csv_reads_the_single_track_file():
    road = vehicle_road(CONFIG, "csv", "half_bus")
    quarter = quarter_tasks.ROADS["csv"](CONFIG, None)
    assert [road.corner("fl").at(t) for t in TIMES] == [quarter.at(t) for t in TIMES]


@pytest.mark.parametrize("vehicle, text, message", [
    ("full_bus", "distance_m,height_m,x,y\n0,0,0,0\n1,0.01,0,0\n2,0,0,0\n3,0,0,0\n",
     r"line 1: 4 columns .*allowed: rows of 'distance_m,left_m,right_m' \(one height per track\) or "
     r"'distance_m,height_m' \(one profile under both tracks\)"),
    ("full_bus", "0,0\n1,0.01\n2,0,0\n3,0,0\n", r"line 3: 3 columns \['2', '0', '0'\]; allowed: rows of two"),
    ("half_bus", "0,0,0\n1,0.01,0\n2,0,0\n3,0,0\n", r"line 1: 3 columns .*allowed: rows of two finite numbers "
                                                    r"'distance_m,height_m'"),
    ("full_bus", "0,0,0\n1,0,0\n2,0,0\n3,0,0\n", r"every height is the same"),
], ids=["full-with-four-columns", "full-short-row", "half-with-two-tracks", "flat"])
def test_csv_with_the_wrong_number_of_tracks_is_one_line(tmp_path, vehicle, text, message):
    path = tmp_path / "road.csv"
    path.write_text(text)
    with pytest.raises(UserError, match=message) as caught:
        csv_tracks(path, CORNERS[vehicle], 10.0, 0.0, WHEELBASE_M)
    assert str(caught.value).startswith(str(path)) and "\n" not in str(caught.value)


def test_one_flat_track_is_allowed(tmp_path):
    path = tmp_path / "road.csv"
    path.write_text("distance_m,left_m,right_m\n0,0,0\n1,0.02,0\n2,0,0\n3,0,0\n")
    road = csv_tracks(path, CORNERS["full_bus"], 2.0, 0.0, WHEELBASE_M)
    assert isinstance(road.corner("fr"), LevelRoad) and road.height(TIMES)[:, 0].max() > 0.01


def test_delayed_road_is_the_road_shifted_in_time_and_refuses_a_road_that_does_not_start_level():
    step = StepRoad(0.1, 0.02, 0.0)
    delayed = DelayedRoad(step, 0.6)
    assert delayed.at(0.61) == step.at(0.61 - 0.6) and delayed.at(0.3) == (0.0, 0.0)
    with pytest.raises(ValueError, match=r"must start level, W\(0\) = 0"):
        DelayedRoad(StepRoad(0.1, 0.02, -1.0), 0.6)
    with pytest.raises(ValueError, match=r"delay_s must be a finite number > 0"):
        DelayedRoad(step, 0.0)


def test_track_road_needs_a_road_for_every_track_it_uses():
    with pytest.raises(ValueError, match=r"corner fr runs on the right track, which has no road"):
        track_road(CORNERS["full_bus"], {"left": BumpRoad(0.1, 1.0, 10.0)}, 6.0, 10.0)
    road = track_road(CORNERS["half_bus"], {"left": BumpRoad(0.1, 1.0, 10.0)}, 6.0, 10.0)  # no right track needed
    assert road.corners == ("fl", "rl")
    with pytest.raises(ValueError, match=r"one road per corner"):
        VehicleRoad(("fl", "rl"), [LevelRoad()], 0.1)
    assert rig_road(("fl", "rl"), StepRoad(0.1, 0.02)).height_m == 0.1


@pytest.mark.parametrize("task, key", [
    ("step", "roads.step.rise_time_s=0.002"),
    ("bump", "roads.bump.length_m=0.05"),
    ("pothole", "roads.pothole.length_m=0.05"),
    ("kerb", "roads.kerb.length_m=0.02"),
])
def test_a_bus_road_rising_within_fewer_than_five_physics_steps_is_refused(task, key):
    # The quarter bus's rule (sim.roads.base.check_rise) holds for every bus road with a rise.
    config = load_config(None, ["run.vehicle=full_bus", key])
    with pytest.raises(UserError, match=r"physics steps .* it needs at least 5") as error:
        vehicle_road(config, task)
    assert str(error.value).startswith(f"--set {key}: roads.{task}.")  # where the value came from
