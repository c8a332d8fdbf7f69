"""Means with 95 % bootstrap confidence intervals over seeds and episodes.

Outcomes are grouped by training seed. The bootstrap is hierarchical: each replicate resamples
seeds with replacement, then episodes with replacement within each drawn seed, so the interval
reflects both how seeds differ and how episodes vary (a flat bootstrap over all episodes would
treat 3 seeds x 20 episodes as 60 independent draws and understate the spread between seeds).
With a single seed it is the ordinary episode bootstrap.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from contactmimic.errors import check


@dataclass(frozen=True)
class Estimate:
    mean: float
    low: float
    high: float
    n: int
    """Number of episodes behind the estimate."""

    def as_dict(self) -> dict:
        return {"mean": self.mean, "ci95": [self.low, self.high], "n": self.n}


def bootstrap_mean(
    groups: Sequence[Sequence[float]], *, replicates: int = 2000, seed: int = 0, level: float = 0.95
) -> Estimate:
    """Mean of all values (each group weighted by its episodes) and its percentile bootstrap CI."""
    groups = [np.asarray(g, dtype=float) for g in groups if len(g)]
    check(len(groups) > 0, "bootstrap_mean needs at least one non-empty group of outcomes.")
    values = np.concatenate(groups)
    mean = float(values.mean())
    if len(values) == 1 or np.all(values == values[0]):
        return Estimate(mean, mean, mean, len(values))
    rng = np.random.default_rng(seed)
    means = np.empty(replicates)
    for r in range(replicates):
        picked = rng.integers(0, len(groups), size=len(groups))
        draws = [groups[g][rng.integers(0, len(groups[g]), size=len(groups[g]))] for g in picked]
        means[r] = np.concatenate(draws).mean()
    alpha = (1.0 - level) / 2
    low, high = np.quantile(means, [alpha, 1.0 - alpha])
    return Estimate(mean, float(low), float(high), len(values))
