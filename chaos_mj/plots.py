"""Figures of a run, in the style of the paper's Fig. 6 (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def block_means(values, block: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Means over consecutive blocks of ``block`` episodes: (last episode of block, mean).

    A last, incomplete block is included when it has at least half a block of episodes.
    """
    values = np.asarray(values, dtype=float)
    ends, means = [], []
    for start in range(0, len(values), block):
        chunk = values[start:start + block]
        if len(chunk) == block or (len(chunk) >= block // 2 and start > 0) or len(values) < block:
            ends.append(start + len(chunk))
            means.append(chunk.mean())
    return np.array(ends), np.array(means)


def learning_curve(metrics: list[dict], path: Path, title: str = "", block: int = 100) -> Path:
    """Fig. 6(a): steps to the goal per episode (grey) and the mean of each 100 (blue)."""
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    if metrics:
        episodes = np.array([row["episode"] for row in metrics])
        steps = np.array([row["steps"] for row in metrics])
        ax.plot(episodes, steps, color="0.6", lw=0.5, label="steps to goal (per episode)")
        ends, means = block_means(steps, block)
        ax.step(ends, means, where="pre", color="tab:blue", lw=2,
                label=f"mean of each {block} episodes")
        ax.set_xlim(0, max(episodes[-1], 1))
    ax.set_ylim(0, None)
    ax.set_xlabel("episode")
    ax.set_ylabel("steps to goal")
    ax.set_title(title or "learning curve")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path
