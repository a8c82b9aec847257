"""Measured two-track profiles (``--road csv`` on the full bus): a column per track, or one profile
under both tracks, and every malformed file refused in one line, exit code 2, before any work."""

import re

import numpy as np
import pytest

from models.bus import CORNERS
from sim import run
from sim.roads.tracks import csv_tracks

TIMES = np.linspace(0.0, 3.0, 301)
ROWS = "0,0\n1,0.02\n2,-0.01\n3,0\n4,0.015\n5,0\n"


def test_a_single_profile_goes_under_both_tracks(tmp_path):
    single, double = tmp_path / "one.csv", tmp_path / "two.csv"
    single.write_text("distance_m,height_m\n" + ROWS)
    double.write_text("distance_m,left_m,right_m\n" + "".join(
        f"{x},{h},{h}\n" for x, h in (row.split(",") for row in ROWS.split())))
    one = csv_tracks(single, CORNERS["full_bus"], 2.0, 0.0, 6.0)
    two = csv_tracks(double, CORNERS["full_bus"], 2.0, 0.0, 6.0)
    heights = one.height(TIMES)
    assert np.array_equal(heights[:, 0], heights[:, 1]) and np.abs(heights[:, 0]).max() > 0.01
    assert np.array_equal(heights, two.height(TIMES)) and np.array_equal(one.rate(TIMES), two.rate(TIMES))
    no_header = tmp_path / "bare.csv"
    no_header.write_text(ROWS)
    assert np.array_equal(csv_tracks(no_header, CORNERS["full_bus"], 2.0, 0.0, 6.0).height(TIMES), heights)


def test_a_single_profile_rolls_nothing(tmp_path):
    path = tmp_path / "one.csv"
    path.write_text("distance_m,height_m\n" + ROWS)
    out = tmp_path / "o"
    assert run.main(["--vehicle", "full_bus", "--ctrl", "passive", "--road", "csv", "--duration", "1",
                     "--set", f"roads.csv.two_track_path={path}", "--set", "roads.csv.speed_m_s=5",
                     "--out", str(out)]) == 0
    import json
    metrics = json.loads((out / "metrics.json").read_text())["metrics"]
    assert metrics["peak_roll_rad"] == 0.0 and metrics["peak_pitch_rad"] > 0


MALFORMED = [
    ("swapped", "distance_m,right_m,left_m\n0,0,0\n1,0.02,0\n2,0,0\n3,0,0\n",
     r"line 1: header 'distance_m,right_m,left_m' does not name the columns; allowed: "
     r"'distance_m,left_m,right_m' or 'distance_m,height_m'"),
    ("other-names", "x,y\n0,0\n1,0.02\n2,0\n3,0\n", r"line 1: header 'x,y' does not name the columns"),
    ("four-columns", "0,0,0,0\n1,0.02,0,0\n2,0,0,0\n3,0,0,0\n", r"line 1: 4 columns"),
    ("one-column", "0\n1\n2\n3\n", r"line 1: 1 columns"),
    ("mixed", "0,0,0\n1,0.02\n2,0,0\n3,0,0\n", r"line 2: 2 columns \['1', '0.02'\]; allowed: rows of three"),
    ("word", "0,0,0\n1,abc,0\n2,0,0\n3,0,0\n", r"line 2: '1,abc,0' is not three numbers"),
    ("nan", "0,0,0\n1,nan,0\n2,0,0\n3,0,0\n", r"line 2: '1,nan,0' is not finite"),
    ("decreasing", "0,0,0\n2,0.02,0\n1,0,0\n3,0,0\n", r"line 3: distance 1.0 does not increase"),
    ("few-rows", "distance_m,left_m,right_m\n0,0,0\n1,0.02,0\n", r"2 data rows; allowed: at least 4"),
    ("empty", "", r"0 data rows; allowed: at least 4"),
    ("only-header", "distance_m,height_m\n", r"0 data rows; allowed: at least 4"),
    ("flat", "0,0.1,0.1\n1,0.1,0.1\n2,0.1,0.1\n3,0.1,0.1\n", r"every height is the same"),
    ("huge", "0,0,0\n1,5000,0\n2,0,0\n3,0,0\n", r"line 2: '1,5000,0' is out of range"),
    ("binary", b"\xff\xfe\x00\x01", r"not UTF-8 text"),
]


@pytest.mark.parametrize("name, text, message", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_every_malformed_file_is_one_line_and_exit_code_2(tmp_path, capsys, name, text, message):
    path = tmp_path / "road.csv"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    out = tmp_path / "o"
    code = run.main(["--vehicle", "full_bus", "--road", "csv", "--set", f"roads.csv.two_track_path={path}",
                     "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and re.search(message, err) and err.count("\n") == 1, err
    assert not out.exists()


@pytest.mark.parametrize("target", ["missing", "folder"])
def test_a_missing_file_or_a_folder_is_one_line(tmp_path, capsys, target):
    path = tmp_path / "nothing.csv"
    if target == "folder":
        path.mkdir()
    code = run.main(["--vehicle", "full_bus", "--road", "csv", "--set", f"roads.csv.two_track_path={path}",
                     "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and re.search(r"nothing.csv.*road profile", err) and err.count("\n") == 1, err
