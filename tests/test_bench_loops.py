"""bench/bench_loops.py: its rows and verdicts (the figures themselves are timings, not checked here)."""

from __future__ import annotations

import importlib.util
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _bench():
    spec = importlib.util.spec_from_file_location("bench_loops", ROOT / "bench" / "bench_loops.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_verdicts_hold_the_issues_targets():
    bench = _bench()
    assert bench.verdict("quarter_bus", "pid", 2.0) == "target <= 2x met"
    assert bench.verdict("quarter_bus", "pid", 2.01) == "target <= 2x NOT met"
    assert bench.verdict("quarter_bus", "nn", 2.6) == "target <= 2.5x NOT met"
    assert bench.verdict("full_bus", "pid", 2.4) == "target <= 2.5x met"
    assert bench.verdict("full_bus", "lqr", 3.2) == "bound <= 3x NOT met"
    assert bench.verdict("quarter_bus", "passive", 2.9) == "bound <= 3x met"


def test_a_row_is_the_episode_over_the_bare_loop(capsys):
    assert _bench().main(["--vehicle", "quarter_bus", "--ctrl", "pid", "--repeats", "1"]) == 0
    printed = capsys.readouterr().out
    bare = float(re.search(r"bare mj_step loop ([\d.]+) ms", printed).group(1))
    loop, episode, ratio, verdict = re.search(r"\| pid \| (\w+) \| ([\d.]+) \| ([\d.]+) \| (.+?) \|",
                                              printed).groups()
    assert loop == "compiled"  # the PID's run qualifies (sim.batch.compiled_episode)
    # the episode steps the same model 5,000 times and more: it cannot cost less than the bare loop
    assert float(ratio) > 1.0
    assert abs(float(episode) / bare - float(ratio)) <= 0.01 * float(ratio) + 0.01
    assert verdict.startswith("target <= 2x ")


def test_bad_repeats_is_one_line_and_exit_2(capsys):
    assert _bench().main(["--repeats", "0"]) == 2
    assert capsys.readouterr().err.strip() == "bench_loops: --repeats 0: must be >= 1"
