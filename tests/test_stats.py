"""Outcome statistics (flightctl.analysis.stats)."""

import pytest

from flightctl.analysis.stats import wilson_interval


def test_wilson_interval_against_a_hand_computed_case():
    """19 of 20, z = 1.96: p = 0.95, z^2/n = 0.19207; centre (0.95 + 0.096037) / 1.19207 = 0.877497,
    half 1.96 sqrt(0.002375 + 0.0024009) / 1.19207 = 0.113628: (0.76387, 0.99112)."""
    lo, hi = wilson_interval(19, 20)
    assert lo == pytest.approx(0.76387, abs=5e-5) and hi == pytest.approx(0.99112, abs=5e-5)


def test_wilson_interval_at_the_ends_and_symmetry():
    lo, hi = wilson_interval(0, 10)  # z^2/(n + z^2) = 3.8415/13.8415 = 0.27753
    assert lo == 0.0 and hi == pytest.approx(0.27753, abs=5e-5)
    lo2, hi2 = wilson_interval(10, 10)
    assert (lo2, hi2) == pytest.approx((1.0 - hi, 1.0))
    a, b = wilson_interval(3, 11)
    c, d = wilson_interval(8, 11)
    assert (a, b) == pytest.approx((1.0 - d, 1.0 - c))
    assert wilson_interval(0, 0) == (0.0, 1.0)


@pytest.mark.parametrize("k, n", [(-1, 5), (6, 5), (1.5, 5), (True, 5)])
def test_wilson_interval_refuses_impossible_counts(k, n):
    with pytest.raises(ValueError):
        wilson_interval(k, n)


@pytest.mark.parametrize("n", [3, 10, 25, 41])  # n where the formula's rounding lands beside 0 or 1
def test_wilson_interval_ends_are_exact_at_no_or_every_success(n):
    assert wilson_interval(0, n)[0] == 0.0 and wilson_interval(n, n)[1] == 1.0
