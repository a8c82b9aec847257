"""bench/nonlinear_verdict.py: which front point it picks at a budget, and its refusals."""
import importlib.util
import pathlib

import pandas as pd
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("nonlinear_verdict", ROOT / "bench" / "nonlinear_verdict.py")
verdict = importlib.util.module_from_spec(spec)
spec.loader.exec_module(verdict)


def _fronts(folder: pathlib.Path) -> None:
    rows = [  # two families, each front in its order (k = 0, 1, 2 along it)
        ("front", "skyhook", 0.30, 0.010, 500.0), ("front", "skyhook", 0.10, 0.020, 1500.0),
        ("front", "skyhook", 0.05, 0.050, 3000.0), ("front", "passive", 0.60, 0.015, 0.0),
        ("front", "passive", 0.40, 0.060, 0.0), ("dominated", "passive", 0.01, 0.001, 0.0)]
    pd.DataFrame(rows, columns=["kind", "family", verdict.WK, verdict.TRAVEL, verdict.FORCE]).to_csv(
        folder / "fronts.csv", index=False)


def test_the_pick_is_the_lowest_wk_front_point_within_the_budgets(tmp_path):
    _fronts(tmp_path)
    by_travel = {family: k for family, k, _ in verdict.picks(tmp_path, 0.03, None)}
    assert by_travel == {"skyhook": 1, "passive": 0}  # not the dominated row, however low its Wk
    by_force = {family: k for family, k, _ in verdict.picks(tmp_path, 0.03, 1000.0)}
    assert by_force == {"skyhook": 0, "passive": 0}
    assert verdict.picks(tmp_path, 0.005, None) == []  # nothing within: no family is named


@pytest.mark.parametrize("argv, says", [(["--seeds", "1"], "--seeds must be at least 2"),
                                        (["--from", "/nonexistent/study"], "no fronts.csv there")])
def test_bad_input_is_one_line_and_exit_2(argv, says, capsys):
    with pytest.raises(SystemExit) as stop:
        verdict.main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert says in err and len(err.strip().splitlines()) == 1
