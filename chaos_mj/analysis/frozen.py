"""How good is a saved policy on its own? Roll it out frozen (learn=False) on fresh layouts.

The training curve scores a policy while it still learns; this scores the policy itself: the
learner of a checkpoint acts, never learning, for `layouts` episodes of the run's task
(optionally with other task options, e.g. an environment change), starting from random
layouts drawn by a generator of their own (`FRESH_LAYOUT_SEED`, never a training seed), so
every checkpoint of every run meets the same layouts. Acting stays deterministic: the
chaotic learner draws no random numbers, and its hidden state carries on from episode to
episode as it did in training.
"""

from __future__ import annotations

import dataclasses
import os

from chaos_mj.training import load_agent, make_env
from chaos_mj.training.episode import run_episode

FRESH_LAYOUT_SEED = 2_000_003
"""Seed of the layouts' generator: far from the run seeds (0, 1, ...) and from the task seeds
derived from them, so the layouts are fresh to every run."""


@dataclasses.dataclass(frozen=True)
class FrozenScore:
    """Success rate and mean steps of a frozen policy over `layouts` episodes."""

    layouts: int
    success: float
    mean_steps: float
    episode: int
    """The checkpoint's episode."""

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def frozen_episodes(loaded, layouts: int = 200, task_options: dict | None = None,
                    seed: int = FRESH_LAYOUT_SEED):
    """Roll the loaded policy (`training.load_agent`'s) out with learn=False on `layouts`
    random layouts of its run's task, with `task_options` on top of the run's own (None: the
    run's task as trained); yields each episode's stats and the env as that episode left it
    (where the robot ended, the layout it began from)."""
    env = make_env(loaded.run_config, task_options)
    env.task.random.seed(seed)
    for _ in range(layouts):
        yield run_episode(env, loaded.agent, learn=False), env


def frozen_score(checkpoint: str | os.PathLike, layouts: int = 200,
                 task_options: dict | None = None, seed: int = FRESH_LAYOUT_SEED) -> FrozenScore:
    """Roll the policy of `checkpoint` (a checkpoint file or a run directory: its latest)
    out frozen (`frozen_episodes`) and score it."""
    loaded = load_agent(checkpoint)
    reached = steps = 0
    for stats, _ in frozen_episodes(loaded, layouts, task_options, seed):
        reached += bool(stats.success)
        steps += stats.steps
    return FrozenScore(layouts, reached / layouts, steps / layouts, loaded.episode)
