"""bench/suite_durations.py: its sums of pytest's durations table, per file and per tier, and its refusals."""

import importlib.util
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

LOG = """\
........ [100%]
============================= slowest durations =============================
12.50s call     tests/test_a.py::test_long[x-1]
2.25s setup    tests/test_a.py::test_long[x-1]
0.75s call     tests/test_b.py::test_short
0.50s teardown tests/test_b.py::test_short
8 passed in 16.00s
"""


def _bench():
    spec = importlib.util.spec_from_file_location("suite_durations", ROOT / "bench" / "suite_durations.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_rows_sum_per_file_and_per_tier(tmp_path, capsys):
    bench = _bench()
    rows = bench.phases(LOG)
    long, short = "tests/test_a.py::test_long[x-1]", "tests/test_b.py::test_short"
    assert rows == [(12.5, "call", long), (2.25, "setup", long), (0.75, "call", short), (0.5, "teardown", short)]
    assert bench.per_file(rows) == {"tests/test_a.py": 14.75, "tests/test_b.py": 1.25}
    (tmp_path / "suite.log").write_text(LOG)
    (tmp_path / "fast.log").write_text("tests/test_b.py::test_short\n\n1 test collected\n")
    assert bench.main([str(tmp_path / "suite.log"), "--fast-ids", str(tmp_path / "fast.log"), "--top", "1"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "4 phases, 16.0 s summed over the workers"
    assert out[1] == "fast tier (-m 'not slow', 1 ids): 1.2 s; slow tier: 14.8 s"
    assert out[3].split() == ["12.50", "call", "tests/test_a.py::test_long[x-1]"] and len(out) == 6
    assert out[5].split() == ["14.75", "tests/test_a.py"]


@pytest.mark.parametrize("text, argv, words", [
    (None, [], "cannot be read"),
    ("3 passed in 1.00s\n", [], "no durations rows (run pytest with --durations=0)"),
    (LOG, ["--top", "0"], "--top 0: must be >= 1"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, text, argv, words):
    log = tmp_path / "suite.log"
    if text is not None:
        log.write_text(text)
    with pytest.raises(SystemExit) as exit_:
        _bench().main([str(log), *argv])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and words in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1 and err.startswith("python bench/suite_durations.py: error: "), err
