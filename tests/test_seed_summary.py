"""sim.analysis.seed_summary: a seed table's cell, "mean +/- sd [worst]"."""

from sim.analysis.seed_summary import summary


def test_mean_sample_sd_and_the_largest_seed():
    assert summary([1.0, 2.0, 6.0], ".2f", False) == "3.00 +/- 2.65 [6.00]"
    assert summary([0.5], ".3f", False) == "0.500"


def test_an_unsettled_seed_counts_as_the_run_s_length_and_makes_the_mean_a_lower_bound():
    assert summary([1.0, None], ".3f", True) == ">= 3.000 +/- 2.828 [> 5]"
    assert summary([None, None], ".3f", True) == "> 5"
    assert summary([1.0, None], ".1f", True, duration_s=10.0) == ">= 5.5 +/- 6.4 [> 10]"
