"""Statistics of flight outcomes: pass rates with their confidence intervals (pure computation)."""

from __future__ import annotations

import math

Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile


def wilson_interval(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (E. B. Wilson, J. Am. Stat. Assoc. 22, 1927):

        centre = (p + z^2/(2n)) / (1 + z^2/n),  half = z sqrt(p(1-p)/n + z^2/(4n^2)) / (1 + z^2/n)

    with p = successes/trials; the default z gives the 95 % interval. Unlike p +/- z sqrt(p(1-p)/n)
    it stays inside [0, 1] and is not empty at 0 or n successes. ``trials`` 0 gives (0, 1)."""
    if isinstance(successes, bool) or isinstance(trials, bool) or int(successes) != successes or int(trials) != trials:
        raise ValueError(f"wilson_interval: successes = {successes!r} and trials = {trials!r} must be whole numbers")
    if not 0 <= successes <= trials:
        raise ValueError(f"wilson_interval: successes = {successes} is out of range [0, trials = {trials}]")
    if trials == 0:
        return 0.0, 1.0
    n = float(trials)
    p = successes / n
    z2 = z * z
    den = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / den
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / den
    # at 0 (n) successes the low (high) end is exactly 0 (1); the formula's rounding leaves ~1e-17
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == trials else min(1.0, centre + half)
    return lo, hi
