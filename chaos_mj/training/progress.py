"""A training hook that prints progress lines: episodes done, recent success, ETA."""

from __future__ import annotations

import sys
import time

from chaos_mj.tasks.base import success_fact


class Progress:
    """Training hook: a line on stdout (flushed, so it comes through a worker process at
    once) every ``every`` episodes and at the last: episodes done, the success rate since
    the previous line and the phase's ETA from its mean rate so far.

    It only reads the task's facts after the episode (``env.task.step_facts()``) and the
    clock, so a run's metrics are byte-identical with and without it.
    """

    def __init__(self, name: str, episodes: int, every: int | None = None, stream=None):
        self.name, self.episodes = name, episodes
        self.every = every or max(1, episodes // 10)
        self.stream = stream
        self._start, self._first = None, 0
        self._hits = self._seen = 0

    def __call__(self, episode: int, agent, env, run_dir) -> None:
        now = time.perf_counter()
        if self._start is None:  # episode 0 (a new phase) or the first one after a resume
            self._start, self._first = now, episode
            if episode == 0:
                return
        success = _success_index(env.task)
        if success is not None:
            self._hits += bool(env.task.step_facts()[success])
        self._seen += 1
        if episode % self.every and episode != self.episodes:
            return
        line = f"{self.name}: {episode}/{self.episodes} episodes"
        if success is not None:
            line += f", success {self._hits / self._seen:.2f} (last {self._seen})"
        done = episode - self._first
        left = (now - self._start) / max(done, 1) * (self.episodes - episode)
        line += (f", ETA {_duration(left)}" if episode < self.episodes else
                 f", took {_duration(now - self._start)}")
        print(line, file=self.stream or sys.stdout, flush=True)
        self._hits = self._seen = 0


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.1f} min"


def _success_index(task) -> int | None:
    facts = tuple(getattr(task, "EPISODE_FACTS", ()))
    fact = success_fact(facts)
    return None if fact is None else facts.index(fact)
