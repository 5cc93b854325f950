"""A claim's verdict over seeds: the mean of one number per seed, its confidence interval,
and whether the interval lies on the claimed side of a threshold.

Each seed gives one number d_i (a paired difference after - before, a ratio, or a value),
so the scatter between seeds is what the interval measures:

    mean  = (1/n) sum_i d_i
    CI    = mean +- t_{0.975, n-1} * sd(d) / sqrt(n)        (Student's t, sd with n - 1)

The claim "d > threshold" holds over the seeds when the whole interval is above the
threshold ("d < threshold": below it). One seed gives no interval and so no verdict over
seeds. Every seed counts, none is dropped as an outlier.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import stats as scipy_stats

CONFIDENCE = 0.95


@dataclasses.dataclass(frozen=True)
class OverSeeds:
    """The verdict over seeds of a claim `d > threshold` (sense ">") or `d < threshold`."""

    values: tuple[float, ...]
    sense: str
    threshold: float
    mean: float
    low: float
    high: float

    @property
    def n(self) -> int:
        return len(self.values)

    @property
    def holds(self) -> bool | None:
        """True or False with >= 2 finite seeds; None with fewer (no interval)."""
        if self.n < 2 or not math.isfinite(self.low):
            return None
        return self.low > self.threshold if self.sense == ">" else self.high < self.threshold

    @property
    def verdict(self) -> str:
        return {True: "holds", False: "not shown", None: "no verdict (one seed)"}[self.holds]

    def text(self, digits: int = 3) -> str:
        """E.g. ``+0.012 [+0.004, +0.020] > 0``."""
        f = f"{{:+.{digits}f}}"
        if self.n < 2:
            return f"{f.format(self.mean)} (1 seed) {self.sense} {self.threshold:g}"
        return (f"{f.format(self.mean)} [{f.format(self.low)}, {f.format(self.high)}] "
                f"{self.sense} {self.threshold:g}")


def over_seeds(values, sense: str, threshold: float = 0.0,
               confidence: float = CONFIDENCE) -> OverSeeds:
    """The mean of `values` (one per seed; non-finite ones are dropped) with its t interval."""
    if sense not in (">", "<"):
        raise ValueError(f"sense must be '>' or '<', got {sense!r}")
    d = np.array([float(v) for v in values], dtype=float)
    d = d[np.isfinite(d)]
    if d.size == 0:
        return OverSeeds((), sense, threshold, math.nan, math.nan, math.nan)
    mean = float(d.mean())
    if d.size < 2:
        return OverSeeds(tuple(d.tolist()), sense, threshold, mean, math.nan, math.nan)
    half = float(scipy_stats.t.ppf(0.5 + confidence / 2, d.size - 1) * d.std(ddof=1)
                 / math.sqrt(d.size))
    return OverSeeds(tuple(d.tolist()), sense, threshold, mean, mean - half, mean + half)
