"""sim.batch's summary: comfort, travel and road-holding columns; repeated runs get a 95 % interval."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from sim.analysis.metrics import METRICS
from sim.batch import summary


def _table(seeds=3):
    rows = []
    for controller in ("pd", "passive"):
        for seed in range(seeds):
            for m1 in (2500.0, 3000.0):
                row = dict(road="iso", controller=controller, seed=seed, m1=m1, m2=320.0, k1=8e4, k2=5e5, c1=350.0,
                           c2=15020.0, status="ok")
                row.update({name: 1.0 + seed + m1 / 1e4 for name in METRICS})
                rows.append(row)
    return pd.DataFrame(rows)


def test_the_summary_has_wk_travel_and_tyre_load_columns():
    text, _ = summary.summary(_table())
    header = text.splitlines()[2]
    for title in ("Wk RMS acc m/s2", "RMS travel m", "RMS Ft/static"):
        assert title in header


def test_repeated_runs_get_the_mean_and_its_95_percent_interval():
    text, _ = summary.summary(_table())
    values = np.array([1.0, 2.0, 3.0]) + 0.25
    half = stats.t.ppf(0.975, 2) * np.std(values, ddof=1) / np.sqrt(3)
    row = next(line for line in text.splitlines() if line.startswith("| iso | pd | 2500.0 | 3 |"))
    assert row.split("|")[5].strip() == f"{values.mean():.3g} ± {half:.3g}"
    assert half == pytest.approx(2.484, abs=1e-3)


def test_no_repeat_section_without_repeated_seeds():
    text, _ = summary.summary(_table(seeds=1))
    assert "repeated runs" not in text
