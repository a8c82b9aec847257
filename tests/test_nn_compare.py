"""python -m sim.compare writes its figures and its table of claims and verdicts."""

import pytest

from sim import compare


@pytest.mark.slow  # about 10 s of CPU: every controller, its figures drawn
def test_compare_writes_figures_and_table(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert compare.main(["--out", str(out), "--duration", "0.5", "--no-robustness"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [".quarter-bus-output", "compare_default.png", "compare_paper.png", "comparison.md"]
    for name in ("compare_default.png", "compare_paper.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = (out / "comparison.md").read_text()
    for name in ("| nn ", "| nn-frozen ", "| nn-table2", "| pi ", "| pd ", "| pid ", "| passive "):
        assert table.count(name) == 2, name
    assert "overshoot < 1 %, settling < 1 s" in table and "verdict" in table
    assert "| nn-table2 (diverged at t=" in table  # Table 2 as published diverges, and says so
    assert "wrote" in capsys.readouterr().out


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_compare_robustness_table_has_every_plant(tmp_path):
    out = tmp_path / "cmp"
    assert compare.main(["--out", str(out), "--duration", "0.2"]) == 0
    table = (out / "comparison.md").read_text()
    for label, _ in compare.PLANT_CHANGES:
        assert table.count(f"| {label} ") == 2, label


def test_bad_weights_is_exit_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert compare.main(["--out", str(out), "--weights", str(tmp_path / "none.pt")]) == 2
    assert "none.pt: weights file not found" in capsys.readouterr().err
    assert not out.exists()


def test_verdicts_follow_the_numbers():
    assert compare._verdict("nn", {"overshoot_pct": 0.5, "settling_time_s": 0.8}) == "holds"
    assert compare._verdict("nn", {"overshoot_pct": 5.0, "settling_time_s": 0.8}) == "overshoot fails; settling holds"
    assert compare._verdict("pid", {"overshoot_pct": 6.0, "settling_time_s": None}) == "holds"
    assert compare._verdict("pi", {}) == "fails (diverged)"
