"""Training runs: N episodes of a learner on a task, written to a run directory.

A run directory (named by task, agent, preset, option hash and seed, CleanRL style) holds

    config.json            the RunConfig and the resolved agent config
    metrics.csv            one row per episode (see METRIC_COLUMNS); byte-identical per seed
    timing.json            wall time and speed (kept apart so metrics stay deterministic)
    checkpoints/ep*.npz    every weight, trace, hidden state and generator state
    learning_curve.png     steps to goal per episode and the mean of each 100 (paper Fig. 6a)

`train(config, run_dir)` starts a run; `train(None, run_dir, resume=True)` continues one from
its last checkpoint and gives the same metrics as an uninterrupted run.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import os
import shutil
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from chaos_mj import learners
from chaos_mj.training import checkpoints as checkpoint
from chaos_mj.errors import UserError
from chaos_mj.training.episode import DivergedError, EpisodeStats, run_episode

METRIC_COLUMNS = ("episode", "steps", "reached", "contact_steps", "return", "mean_abs_td",
                  "mean_output_change", "hidden_saturation", "env_steps")


@dataclasses.dataclass
class RunConfig:
    """Everything that defines a training run; saved as config.json in its directory."""

    task: str = "reach_avoid"
    """Task name in the `tasks` registry."""
    task_options: dict = dataclasses.field(default_factory=dict)
    """Options passed to `tasks.load` (e.g. {"obstacle_radius": 2.0})."""
    agent: str = "chaotic"
    """Learner, a key of `chaos_mj.learners.LEARNERS` (chaotic, noise)."""
    preset: str = "default"
    """Named preset of the learner's config."""
    agent_options: dict = dataclasses.field(default_factory=dict)
    """Overrides of the preset's fields (e.g. {"actor_eta": 0.005})."""
    seed: int = 0
    """Seeds the learner's initial weights and the task's layouts (through one SeedSequence)."""
    episodes: int = 5000
    """Episodes to train (a resumed run may raise it to train longer)."""
    max_env_steps: int | None = None
    """Stop early once this many environment steps are done (None: no limit)."""
    checkpoint_every: int = 250
    """Episodes between checkpoints (one is also written at episode 0 and at the end)."""

    def validate(self) -> "RunConfig":
        for name in ("seed", "episodes", "checkpoint_every"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise UserError(f"{name} must be an integer, got {value!r}")
        if self.episodes < 1:
            raise UserError(f"episodes must be a positive integer, got {self.episodes}")
        if self.checkpoint_every < 1:
            raise UserError(f"checkpoint_every must be positive, got {self.checkpoint_every}")
        if self.seed < 0:
            raise UserError(f"seed must be >= 0, got {self.seed}")
        if self.max_env_steps is not None and (
                isinstance(self.max_env_steps, bool) or not isinstance(self.max_env_steps, int)
                or self.max_env_steps < 1):
            raise UserError(f"max_env_steps must be a positive integer, got {self.max_env_steps!r}")
        for name in ("task_options", "agent_options"):
            if not isinstance(getattr(self, name), dict):
                raise UserError(f"{name} must be a mapping")
        learners.learner_spec(self.agent).make_config(self.preset, self.agent_options)
        return self

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "RunConfig":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise UserError(f"unknown run config field(s) {', '.join(unknown)}; "
                            f"valid fields: {', '.join(sorted(names))}")
        return cls(**d).validate()

    def run_name(self) -> str:
        """task-agent-preset[-hash of options]-seedN; the hash names non-default options."""
        name = f"{self.task}-{self.agent}-{self.preset}"
        options = {"task": self.task_options, "agent": self.agent_options}
        if self.task_options or self.agent_options:
            digest = hashlib.sha1(json.dumps(options, sort_keys=True).encode()).hexdigest()[:8]
            name += f"-{digest}"
        return f"{name}-seed{self.seed}"


@dataclasses.dataclass
class RunResult:
    run_dir: Path
    metrics: list[dict]
    wall_time: float
    stopped: str
    """"done", "max_env_steps" or "interrupted"."""


# ---------------------------------------------------------------------------- building

def seeds_for(seed: int) -> tuple[int, int]:
    """Independent agent and task seeds derived from the run seed."""
    agent_seed, task_seed = np.random.SeedSequence(seed).generate_state(2)
    return int(agent_seed), int(task_seed)


def make_env(config: RunConfig, task_options: dict | None = None):
    from chaos_mj import tasks  # the learner's modules never import MuJoCo; only the runner does

    options = config.task_options if task_options is None else task_options
    try:
        return tasks.load(config.task, seed=seeds_for(config.seed)[1], **options)
    except tasks.TaskError as exc:
        raise UserError(str(exc)) from None


def make_agent(config: RunConfig, env=None):
    """The untrained learner of a run (same seed, same initial weights as the run had),
    sized from the specs of the run's task (`env`, or one built from the config)."""
    env = make_env(config) if env is None else env
    agent_config = learners.learner_spec(config.agent).make_config(config.preset,
                                                                    config.agent_options)
    return learners.build_learner(config.agent, agent_config, env.observation_spec(),
                                  env.action_spec(), seeds_for(config.seed)[0])


# ---------------------------------------------------------------------------- run directory

def default_run_dir(config: RunConfig, root: str | os.PathLike = "runs") -> Path:
    return Path(root) / config.run_name()


def _holds_results(path: Path) -> bool:
    return path.is_dir() and any((path / name).exists()
                                 for name in ("config.json", "metrics.csv", "checkpoints"))


def read_run_config(run_dir: Path) -> RunConfig:
    path = Path(run_dir) / "config.json"
    if not path.is_file():
        raise UserError(f"{run_dir} is not a run directory (no config.json)")
    try:
        data = json.loads(path.read_text())
        return RunConfig.from_dict(data["run"])
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise UserError(f"{path} is not a valid run config ({exc})") from None


def _write_config(run_dir: Path, config: RunConfig, agent) -> None:
    payload = {"run": config.to_dict(), "agent_config": agent.config.to_dict(),
               "run_name": config.run_name()}
    _atomic_write(run_dir / "config.json", json.dumps(payload, indent=2) + "\n")


def _record_episode_target(run_dir: Path, config: RunConfig) -> None:
    """On resume: write a raised `episodes` into config.json, keeping everything else."""
    path = run_dir / "config.json"
    payload = json.loads(path.read_text())
    if payload["run"].get("episodes") != config.episodes:
        payload["run"]["episodes"] = config.episodes
        _atomic_write(path, json.dumps(payload, indent=2) + "\n")


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def read_metrics(run_dir: Path) -> list[dict]:
    """The metrics table of a run, as a list of typed dicts."""
    path = Path(run_dir) / "metrics.csv"
    if not path.is_file():
        raise UserError(f"{run_dir} has no metrics.csv")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return [_typed_row(row) for row in rows]


def _typed_row(row: dict) -> dict:
    out = {}
    for key, value in row.items():
        if key in ("episode", "steps", "contact_steps", "env_steps"):
            out[key] = int(value)
        elif key == "reached":
            out[key] = value == "1"
        else:
            out[key] = float(value)
    return out


def _metric_line(row: dict) -> str:
    values = []
    for column in METRIC_COLUMNS:
        value = row[column]
        if isinstance(value, bool):
            values.append("1" if value else "0")
        elif isinstance(value, float):
            values.append(repr(value))  # shortest round-trip text: deterministic and exact
        else:
            values.append(str(value))
    return ",".join(values) + "\n"


# ---------------------------------------------------------------------------- training

Hook = Callable[[int, Any, Any, Path], None]


def train(config: RunConfig | None, run_dir: str | os.PathLike, *, resume: bool = False,
          overwrite: bool = False, progress: bool = True,
          hooks: tuple[Hook, ...] = (), episodes: int | None = None) -> RunResult:
    """Train (or resume) the run in ``run_dir`` and return its metrics.

    New runs refuse a directory that already holds results unless ``overwrite``; then the
    new run trains in ``RUN_DIR.partial`` and replaces the old one only once it has finished,
    so a failed run never destroys earlier results. ``resume`` continues from the last
    checkpoint (``episodes`` may raise the target). ``hooks`` are called as
    ``hook(episode, agent, env, run_dir)`` at episode 0 and after every episode.
    """
    run_dir = Path(run_dir)
    if resume:
        if not _holds_results(run_dir):
            raise UserError(f"cannot resume {run_dir}: it holds no run (no config.json)")
        config = read_run_config(run_dir)
        if episodes is not None:
            config = dataclasses.replace(config, episodes=episodes).validate()
        return _train_in(run_dir, config, progress, hooks, resume=True)
    if config is None:
        raise UserError("a new run needs a config")
    config.validate()
    if _holds_results(run_dir):
        if not overwrite:
            raise UserError(f"{run_dir} already holds results; pass --resume {run_dir} to "
                            "continue it or --overwrite to replace it")
        staging = run_dir.with_name(run_dir.name + ".partial")
        shutil.rmtree(staging, ignore_errors=True)
        result = _train_in(staging, config, progress, hooks, resume=False)
        if result.stopped == "interrupted":
            print(f"interrupted: the partial run is in {staging}; {run_dir} is unchanged")
            return result
        shutil.rmtree(run_dir)
        os.replace(staging, run_dir)
        result.run_dir = run_dir
        return result
    return _train_in(run_dir, config, progress, hooks, resume=False)


def _train_in(run_dir: Path, config: RunConfig, progress: bool, hooks, resume: bool) -> RunResult:
    env = make_env(config)
    agent = make_agent(config, env)
    run_dir.mkdir(parents=True, exist_ok=True)
    ckpt_dir = run_dir / "checkpoints"
    if resume:
        saved = checkpoint.load(checkpoint.latest(ckpt_dir))
        checkpoint.restore(saved, agent, env)
        _record_episode_target(run_dir, config)
        episode, env_steps = saved.episode, saved.env_steps
        metrics = read_metrics(run_dir)[:episode] if episode else []
        if len(metrics) != episode:
            raise UserError(f"{run_dir}/metrics.csv has {len(metrics)} rows but the last "
                            f"checkpoint is at episode {episode}")
    else:
        _write_config(run_dir, config, agent)
        episode, env_steps, metrics = 0, 0, []
        checkpoint.save(ckpt_dir, agent, env, episode=0, env_steps=0)
        for hook in hooks:
            hook(0, agent, env, run_dir)

    # Rewrite the table up to the checkpoint (drops rows a crash left after it), then append.
    metrics_file = open(run_dir / "metrics.csv", "w", newline="")
    metrics_file.write(",".join(METRIC_COLUMNS) + "\n")
    metrics_file.writelines(_metric_line(row) for row in metrics)
    bar = _progress_bar(progress, config.episodes, episode, metrics)
    clock = _SessionClock(run_dir / "timing.json", resume)
    stopped = "done"
    # State at the start of the running episode: saved if the user interrupts mid-episode.
    boundary = checkpoint.snapshot(agent, env, episode, env_steps)
    try:
        while episode < config.episodes:
            if config.max_env_steps is not None and env_steps >= config.max_env_steps:
                stopped = "max_env_steps"
                break
            try:
                stats = run_episode(env, agent, learn=True)
            except DivergedError as exc:
                raise _diverged(run_dir, episode, str(exc)) from None
            if not agent.weights_finite():
                raise _diverged(run_dir, episode, "weights became NaN or inf")
            episode += 1
            env_steps += stats.steps
            row = _row(episode, stats, env_steps)
            metrics.append(row)
            metrics_file.write(_metric_line(row))
            for hook in hooks:
                hook(episode, agent, env, run_dir)
            if episode % config.checkpoint_every == 0 or episode == config.episodes:
                metrics_file.flush()
                checkpoint.save(ckpt_dir, agent, env, episode=episode, env_steps=env_steps)
                clock.record(metrics)  # a session killed later keeps its time up to here
            boundary = checkpoint.snapshot(agent, env, episode, env_steps)
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(_postfix(metrics), refresh=False)
    except KeyboardInterrupt:
        stopped = "interrupted"
        checkpoint.save_snapshot(ckpt_dir, boundary)
        print(f"\ninterrupted: checkpoint at episode {boundary.episode} in {ckpt_dir}; "
              f"continue with: chaos-mj train --resume {run_dir}")
    finally:
        metrics_file.close()
        if bar is not None:
            bar.close()
    if stopped == "max_env_steps":  # keep the final state too
        checkpoint.save(ckpt_dir, agent, env, episode=episode, env_steps=env_steps)
    wall = clock.record(metrics)
    from chaos_mj.viz import plots

    plots.learning_curve(metrics, run_dir / "learning_curve.png", title=config.run_name())
    return RunResult(run_dir=run_dir, metrics=metrics, wall_time=wall, stopped=stopped)


def _row(episode: int, stats: EpisodeStats, env_steps: int) -> dict:
    return {"episode": episode, "steps": stats.steps, "reached": stats.reached,
            "contact_steps": stats.contact_steps, "return": stats.ret,
            "mean_abs_td": stats.mean_abs_td, "mean_output_change": stats.mean_output_change,
            "hidden_saturation": stats.hidden_saturation, "env_steps": env_steps}


def _diverged(run_dir: Path, episode: int, what: str) -> UserError:
    last = checkpoint.latest(run_dir / "checkpoints")
    return UserError(f"training diverged in episode {episode + 1}: {what}; the last good "
                     f"checkpoint {last} is kept (lower actor_eta or critic_eta and start again)")


class _SessionClock:
    """Wall time of this training session, kept in timing.json after the earlier sessions'.

    `record` rewrites the file with this session's time so far (at every checkpoint and at
    the end), so a session that is killed keeps its time up to its last checkpoint, the point
    a resume continues from. Returns the seconds elapsed."""

    def __init__(self, path: Path, resumed: bool):
        self.path, self.start, self.earlier = path, time.perf_counter(), []
        if resumed and path.is_file():
            try:
                self.earlier = json.loads(path.read_text()).get("sessions", [])
            except json.JSONDecodeError:
                self.earlier = []

    def record(self, metrics: list[dict]) -> float:
        wall = time.perf_counter() - self.start
        steps = metrics[-1]["env_steps"] if metrics else 0
        session = {"wall_seconds": round(wall, 3), "episodes_total": len(metrics),
                   "env_steps_total": steps}
        text = json.dumps({"sessions": self.earlier + [session]}, indent=2) + "\n"
        _atomic_write(self.path, text)
        return wall


# ---------------------------------------------------------------------------- progress

def _progress_bar(enabled: bool, total: int, done: int, metrics: list[dict]):
    if not enabled:
        return None
    from tqdm import tqdm

    bar = tqdm(total=total, initial=done, unit="ep", dynamic_ncols=True)
    if metrics:
        bar.set_postfix_str(_postfix(metrics))
    return bar


def _postfix(metrics: list[dict], window: int = 100) -> str:
    recent = metrics[-window:]
    success = sum(row["reached"] for row in recent) / len(recent)
    steps = sum(row["steps"] for row in recent) / len(recent)
    return f"success {success:.2f}, steps {steps:.0f} (last {len(recent)})"


# ---------------------------------------------------------------------------- loading

@dataclasses.dataclass
class LoadedAgent:
    agent: Any
    task_name: str
    task_options: dict
    episode: int
    run_config: RunConfig


def load_agent(path: str | os.PathLike) -> LoadedAgent:
    """The learner saved in a run directory (its latest checkpoint) or a checkpoint file."""
    path = Path(path)
    if path.is_dir():
        run_dir, ckpt = path, checkpoint.latest(path / "checkpoints")
    elif path.is_file():
        ckpt = path
        run_dir = path.parent.parent
    else:
        raise UserError(f"no run directory or checkpoint at {path}")
    config = read_run_config(run_dir)
    saved = checkpoint.load(ckpt)
    agent = make_agent(config)
    checkpoint.restore(saved, agent, env=None)
    return LoadedAgent(agent=agent, task_name=config.task, task_options=dict(config.task_options),
                       episode=saved.episode, run_config=config)

