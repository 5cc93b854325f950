"""Figures of runs, in the style of the paper's Fig. 6 (matplotlib, no display needed).

Every function takes plain data (metrics rows, Lyapunov rows, `analysis.trajectories.Trajectory`s),
writes one PNG and returns its path. A *series* is one seed's data over one or more training
phases, laid end to end: ``Series(label, metrics, lyapunov, change_episode)``, with episode
numbers already counted from the start of the first phase.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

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


def learning_curve(metrics: list[dict], path: Path, title: str = "", block: int = 100,
                   success_column: str | None = None) -> Path:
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


SEED_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


@dataclasses.dataclass
class Series:
    label: str
    metrics: list[dict]
    lyapunov: list[dict] = dataclasses.field(default_factory=list)
    change_episode: int | None = None
    """Episode after which the environment was changed (None: no change)."""


def _colour(i: int) -> str:
    return SEED_COLOURS[i % len(SEED_COLOURS)]


def _mark_change(ax, series: list[Series]) -> None:
    changes = sorted({s.change_episode for s in series if s.change_episode is not None})
    for i, episode in enumerate(changes):
        ax.axvline(episode, color="k", ls="--", lw=1,
                   label="environment changed" if i == 0 else None)


def _save(fig, path) -> Path:
    path = Path(path)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _plot_block_means(ax, s: Series, column: str, block: int, **style) -> None:
    """Means of each `block` episodes as flat segments over their episodes, computed and
    drawn within each phase (no block spans the environment change)."""
    rows = s.metrics
    cut = len(rows) if s.change_episode is None else sum(r["episode"] <= s.change_episode
                                                         for r in rows)
    for part in (rows[:cut], rows[cut:]):
        if not part:
            continue
        ends, means = block_means([r[column] for r in part], block)
        start = part[0]["episode"] - 1
        ax.step(np.concatenate([[start], start + ends]), np.append(means, means[-1]),
                where="post", **style)
        style.pop("label", None)  # one legend entry per series


def learning_curves(series: list[Series], path, block: int = 100) -> Path:
    """Fig. 6(a) for several seeds and phases: steps per episode (faint) and 100-episode means."""
    fig, ax = plt.subplots(figsize=(8, 4.2), dpi=110)
    for i, s in enumerate(series):
        steps = np.array([r["steps"] for r in s.metrics], dtype=float)
        episodes = np.array([r["episode"] for r in s.metrics])
        ax.plot(episodes, steps, color=_colour(i), lw=0.3, alpha=0.25)
        _plot_block_means(ax, s, "steps", block, color=_colour(i), lw=2,
                          label=f"{s.label}: mean of each {block}")
    _mark_change(ax, series)
    ax.set(xlabel="episode", ylabel="steps to goal", title="learning curve (Fig. 6a)")
    ax.set_ylim(0, None)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def exploration(series: list[Series], path, block: int = 100) -> Path:
    """Exploration over training: per-episode mean |o_t - o_{t-1}| and the fraction of
    saturated hidden units (|x| > 0.45), as means of each `block` episodes."""
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), dpi=110, sharex=True)
    for column, ax, label in (("mean_output_change", axes[0], "mean |output change| a step"),
                              ("hidden_saturation", axes[1], "saturated hidden units")):
        for i, s in enumerate(series):
            _plot_block_means(ax, s, column, block, color=_colour(i), lw=2, label=s.label)
        _mark_change(ax, series)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_title(f"exploration (means of each {block} episodes)")
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("episode")
    return _save(fig, path)


def lyapunov(series: list[Series], path) -> Path:
    """Fig. 6(d): the one-step exponent of the closed loop (the paper's measure), its
    network-only part, and the renormalised multi-step (Benettin) estimate."""
    panels = (("le_closed_loop", "one step, whole system (paper's measure)"),
              ("le_network", "one step, network only (same next input)"),
              ("le_benettin", "renormalised over many steps, whole system (Benettin)"))
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 7.5), dpi=110, sharex=True)
    for ax, (column, title) in zip(axes, panels):
        for i, s in enumerate(series):
            if s.lyapunov:
                episodes = [r["episode"] for r in s.lyapunov]
                ax.plot(episodes, [r[column] for r in s.lyapunov], "-o", ms=2.5, lw=1.2,
                        color=_colour(i), label=s.label)
        ax.axhline(0.0, color="0.3", lw=0.8)
        _mark_change(ax, series)
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("Lyapunov exponent")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("episode")
    fig.suptitle("Lyapunov exponent on 64 fixed layouts (Fig. 6d)", fontsize=11)
    return _save(fig, path)


def trajectories(panels: list[tuple[str, list]], path, title: str = "") -> Path:
    """Fig. 6(b, c): one row per state of learning, one column per goal bearing. Robot
    frame: the robot starts at the centre facing up; the goal disc (green), the obstacle
    (black) and the area where the robot touches it (obstacle + robot radius, red), the
    walls (grey), the path (blue), its end (x)."""
    n_cols = max(len(t) for _, t in panels)
    fig, axes = plt.subplots(len(panels), n_cols, figsize=(2.0 * n_cols, 2.25 * len(panels)),
                             dpi=110, squeeze=False)
    for row, (label, rollouts) in enumerate(panels):
        for col in range(n_cols):
            ax = axes[row, col]
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_aspect("equal")
            if col >= len(rollouts):
                ax.axis("off")
                continue
            _draw_trajectory(ax, rollouts[col])
        axes[row, 0].set_ylabel(label, fontsize=9)
    if title:
        fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def _draw_trajectory(ax, t) -> None:
    reach = math.hypot(*t.goal_rel) + t.collision_radius + 2.0
    ax.plot(t.walls[:, 0], t.walls[:, 1], color="0.6", lw=1.5)
    ax.add_patch(Circle(t.obstacle_rel, t.collision_radius, color="tab:red", alpha=0.25, lw=0))
    ax.add_patch(Circle(t.obstacle_rel, t.obstacle_radius, color="k", alpha=0.6, lw=0))
    ax.add_patch(Circle(t.goal_rel, t.goal_radius, color="tab:green", alpha=0.7, lw=0))
    ax.add_patch(Circle((0, 0), t.collision_radius - t.obstacle_radius, fill=False, lw=0.8))
    ax.plot(t.path[:, 0], t.path[:, 1], color="tab:blue", lw=0.8)
    ax.plot(t.path[-1, 0], t.path[-1, 1], "x", color="tab:blue", ms=5)
    ax.annotate("", xy=(0, 1.2), xytext=(0, 0),
                arrowprops=dict(arrowstyle="->", color="k", lw=1.2))
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    outcome = f"goal in {t.steps}" if t.reached else f"no goal ({t.steps})"
    if t.contact_steps:
        outcome += f", hit {t.contact_steps}"
    ax.set_title(f"{45 * t.bearing} deg: {outcome}", fontsize=7)
