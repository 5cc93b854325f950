"""Statistics of runs: episodes to a trailing success rate, final numbers, bootstrap CIs."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

WINDOW = 100
"""Episodes in the trailing window of "final" numbers and of the success-rate target."""
SUCCESS_TARGET = 0.9
"""Trailing-window success rate that counts as "learned"."""
BOOTSTRAP_RESAMPLES = 10_000
BOOTSTRAP_SEED = 0
"""Fixed, so that a summary is a pure function of the metrics (identical on every re-run)."""

# ============================================================================ statistics

class Milestone(NamedTuple):
    episode: int
    """1-based episode number."""
    env_steps: int
    """Environment steps done by the end of that episode."""


def trailing_mean(values, window: int = WINDOW) -> np.ndarray:
    """Mean over the last ``window`` values at each index (fewer at the start)."""
    values = np.asarray(values, dtype=float)
    sums = np.concatenate(([0.0], np.cumsum(values)))
    ends = np.arange(1, len(values) + 1)
    starts = np.maximum(ends - window, 0)
    return (sums[ends] - sums[starts]) / (ends - starts)


def success_flags(rows: list[dict], success_column: str | None) -> list[bool]:
    """Whether each metrics row's episode succeeded: its ``success_column``, the column of
    the task's success fact (`RunDirectory.success_column()`; the task names it, nothing
    here does). None, a task without a success fact: no episode succeeds."""
    if success_column is None:
        return [False] * len(rows)
    return [bool(r[success_column]) for r in rows]


def episodes_to_success(rows: list[dict], success_column: str | None,
                        target: float = SUCCESS_TARGET,
                        window: int = WINDOW) -> Milestone | None:
    """The first episode whose trailing-``window`` success rate is >= ``target`` (a full
    window: never before episode ``window``), with the env steps done by then; None if
    never. ``rows`` are metrics rows (``success_column``, ``env_steps``) in episode order."""
    if len(rows) < window or success_column is None:
        return None
    # Integer counts, so 90 of 100 compares as exactly 0.9.
    hits = np.cumsum(success_flags(rows, success_column))
    in_window = hits[window - 1:] - np.concatenate(([0], hits[:-window]))
    reached = np.flatnonzero(in_window / window >= target)
    if not reached.size:
        return None
    row = rows[reached[0] + window - 1]
    return Milestone(int(row["episode"]), int(row["env_steps"]))


def final_stats(rows: list[dict], success_column: str | None,
                window: int = WINDOW) -> tuple[float | None, float | None]:
    """(success rate, mean steps) over the last ``window`` rows; (None, None) if none, and a
    success of None for a task without a success fact (``success_column`` None)."""
    recent = rows[-window:]
    if not recent:
        return None, None
    success = (float(np.mean(success_flags(recent, success_column)))
               if success_column is not None else None)
    return success, float(np.mean([r["steps"] for r in recent]))


class Estimate(NamedTuple):
    mean: float
    low: float
    high: float
    """The 95 % bootstrap interval of the mean over seeds."""


def bootstrap_ci(values, resamples: int = BOOTSTRAP_RESAMPLES,
                 seed: int = BOOTSTRAP_SEED) -> Estimate | None:
    """Mean of per-seed values and its 95 % percentile bootstrap CI; None for no values.

    Deterministic (fixed generator seed); with one value the interval is that value."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return None
    means, low, high = bootstrap_band(values[:, None], resamples, seed)
    return Estimate(float(means[0]), float(low[0]), float(high[0]))


def bootstrap_band(values: np.ndarray, resamples: int = BOOTSTRAP_RESAMPLES,
                   seed: int = BOOTSTRAP_SEED) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For a (seeds x points) array: the mean over seeds and the 2.5 / 97.5 percentiles of
    ``resamples`` resampled means, per point. The resamples are drawn as how often each
    seed is picked (multinomial), so the cost is resamples x seeds, not x points."""
    values = np.asarray(values, dtype=float)
    n = values.shape[0]
    rng = np.random.default_rng(seed)
    counts = rng.multinomial(n, np.full(n, 1.0 / n), size=resamples)
    means = counts @ values / n
    low, high = np.percentile(means, [2.5, 97.5], axis=0)
    return values.mean(axis=0), low, high
