"""sim.analysis.report.road_tables: the loop of the analysis commands (budget, effective, bus_objectives), its hooks."""

from __future__ import annotations

import pytest

from sim import cli
from sim.analysis.report import ANALYSIS_ROADS, road_tables
from sim.errors import UserError


def _main(argv, calls, check=None, after=None) -> int:
    parser = cli.ArgumentParser(prog="prog")
    parser.add_argument("--vehicle", action="append")

    def table(vehicle, label, road, overrides):
        calls.append((vehicle, road))
        return f"{vehicle} {label} {overrides}"

    return road_tables(parser, argv, lambda args: args.vehicle or ["a"], table, check, after)


def test_each_vehicle_and_road_then_the_after_text_with_the_checks_value(capsys):
    calls = []
    after = lambda vehicle, roads, checked: f"after {vehicle} {[r[1] for r in roads]} {checked}"  # noqa: E731
    assert _main(["--vehicle", "a", "--vehicle", "b", "--road", "bump"], calls, lambda args: 7, after) == 0
    assert calls == [("a", "bump"), ("b", "bump")]
    label, _, overrides = ANALYSIS_ROADS[1]
    assert capsys.readouterr().out == f"a {label} {overrides}\n\nafter a ['bump'] 7\n\nb {label} {overrides}\n\nafter b ['bump'] 7\n\n"
    calls.clear()
    assert _main([], calls, after=lambda *_: None) == 0  # no check, no after text: the tables alone, every road
    assert calls == [("a", road) for _, road, _ in ANALYSIS_ROADS]
    assert capsys.readouterr().out.count("\n\n") == len(ANALYSIS_ROADS)


@pytest.mark.parametrize("argv", [["--road", "kerb"], []])
def test_bad_input_or_a_refused_check_is_one_line_exit_2_and_no_table(argv, capsys):
    def refuse(args):
        raise UserError("--folder 'x': not a folder")

    calls = []
    assert _main(argv, calls, refuse) == 2
    printed = capsys.readouterr()
    assert calls == [] and printed.out == "" and printed.err.count("\n") == 1
    assert ("--road" if argv else "not a folder") in printed.err
