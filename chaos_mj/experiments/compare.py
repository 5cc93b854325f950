"""Side by side on a task (default reach_avoid): the chaos-based learners, the noise baseline, PPO, RecurrentPPO.

    chaos-mj compare                                    # 3 seeds, 300k steps each
    chaos-mj compare --seeds 5 --env-steps 1000000 --agents chaotic,noise,ppo --out runs/compare
    chaos-mj compare ... --task-option goal_drive_floor=0   # task options, repeatable
    chaos-mj compare --task rooms --agents chaotic,noise    # any task

Every learner runs on the same seeds (the run seed gives the task seed, so episode k starts
from the same layout for every learner) for the same number of environment steps; runs go
in parallel, one process per core. The actor-critics are ordinary run directories trained
by the sweep's runner (`chaos_mj.experiments.sweep.run_sweep`): a finished one is skipped
when the command runs again, an interrupted one resumed. Writes to OUT:

    compare.md     the tables (also printed): per learner and per run
    compare.csv    one row per run
    compare.png    steps to the goal (100-episode mean) against environment steps
    runs/          each run's own directory (the actor-critics' run directories, the
                   baselines' episodes)

Metrics, over the episodes that ended within the budget: success rate and mean steps per
episode (a failure counts its full length, time_limit_steps) over the last 100 episodes;
the task's other episode facts over the same episodes, for every learner alike (rooms: the
share that pressed the button and went through the door, the steps touching a wall), which
say where a learner that does not succeed stops;
environment steps when the 100-episode success rate first reaches 0.9 (the sweep's
`episodes_to_success`, the one definition); wall time of the run (the actor-critics: their
training sessions, from timing.json; a baseline: the whole job), and that time per
environment step of the run.

The baselines (`chaos_mj.experiments.baselines`) are Stable-Baselines3's PPO("MlpPolicy")
and sb3-contrib's RecurrentPPO("MlpLstmPolicy"), with their default hyper-parameters, on the
Gymnasium environment (tasks.gym_env), actions rescaled to [-1, 1] as SB3 recommends; an
episode's success is the task's success fact at its end (reach_avoid: the goal reached), the
environment's ``info["is_success"]``. They need `pip install torch` (the CPU build) and
`pip install "chaos-mj[baselines]"`.
"""

from __future__ import annotations

import concurrent.futures
import csv
import dataclasses
import multiprocessing
import os
import time
import warnings
from pathlib import Path

import gymnasium
import numpy as np

from chaos_mj import learners
from chaos_mj.errors import UserError
from chaos_mj.experiments import parent_death
from chaos_mj.experiments.baselines import BASELINES, INSTALL
from chaos_mj.experiments.sweep.stats import (  # the sweep's definitions, shared
    SUCCESS_TARGET,  # noqa: F401 (compare.SUCCESS_TARGET, as before)
    WINDOW,
    episodes_to_success,
    final_stats,
    success_flags,
    trailing_mean,
)
from chaos_mj.training import RunConfig

AGENTS = (*learners.LEARNERS, *BASELINES)
"""Every registered learner, then the baselines (the libraries', no registered learner)."""
SUCCESS = "success"
"""A run's episodes' column of the task's success fact (compare's own name for it)."""
EPISODE_COLUMNS = ("episode", "steps", SUCCESS, "env_steps")
"""The first columns of every run's ``episodes.csv`` and of `RunLog.episodes`; the task's
other facts (`Job.facts`) follow."""
_LOOKS = {"chaotic": ("tab:red", "chaotic (ChNN, causality traces)"),
          "noise": ("tab:blue", "noise actor-critic (Fig. 4a)"),
          "td3_cbrl": ("tab:purple", "TD3-CBRL (chaotic reservoir, TD3 readout)"),
          "ppo": ("tab:green", BASELINES["ppo"].label),
          "recurrent_ppo": ("tab:olive", BASELINES["recurrent_ppo"].label)}
"""Colour and label of the agents named so far; a learner registered later gets one of
matplotlib's cycle colours and its own name."""
COLORS = {agent: _LOOKS.get(agent, (f"C{i}", agent))[0] for i, agent in enumerate(AGENTS)}
LABELS = {agent: _LOOKS.get(agent, (f"C{i}", agent))[1] for i, agent in enumerate(AGENTS)}


@dataclasses.dataclass(frozen=True)
class Job:
    """One learner on one seed: the run's `RunConfig` (the one description of a run; a
    baseline job's names its baseline, no registered learner, and is never validated) and
    what is compare's own, the env-step budget and the run directory."""

    config: RunConfig = dataclasses.field(hash=False)
    """Task, task options, agent, preset, agent options and seed (a baseline derives the same
    task seed from it and uses its task options; its preset and agent options are unused)."""
    env_steps: int
    """Environment steps to train for."""
    run_dir: Path
    """Where the run writes its own files."""
    facts: tuple = ()
    """The task's episode facts besides its success (`tasks.base.Fact`, task order): columns
    of the run's episodes, a counted one as its steps, the others 0 or 1."""

    @property
    def agent(self) -> str:
        return self.config.agent

    @property
    def seed(self) -> int:
        return self.config.seed

    @property
    def is_baseline(self) -> bool:
        return self.config.agent in BASELINES


class RunsFailed(UserError):
    """Some runs of the comparison failed: no tables are written."""


@dataclasses.dataclass
class RunLog:
    """What a run did: per-episode rows (`EPISODE_COLUMNS`) and wall time."""

    job: Job
    episodes: list[dict]
    wall_time: float


# ---------------------------------------------------------------------------- running

def run_config(job: Job) -> RunConfig:
    """The RunConfig an actor-critic job trains: its own, stopped at the env-step budget."""
    return dataclasses.replace(job.config, episodes=job.env_steps, max_env_steps=job.env_steps,
                               checkpoint_every=job.env_steps).validate()


def make_jobs(agents, seeds, env_steps: int, out: Path, presets: dict | None = None,
              agent_options: dict | None = None, task_options: dict | None = None,
              task: str = "reach_avoid") -> list[Job]:
    """Every agent on every seed, the baselines (the slowest) first, each in
    OUT/runs/<agent>-seed<N>.
    `presets` and `agent_options` are per agent ("chaotic", "noise"; default: the default
    preset, no overrides), `task` (any task name) and `task_options` for every learner. A bad
    task, task options and learner fields raise UserError here, before any run starts."""
    from chaos_mj import tasks
    from chaos_mj.training import make_env

    presets, agent_options = presets or {}, agent_options or {}
    task_options = dict(task_options or {})
    task = tasks.canonical_name(task)
    # bad ones fail here, not in a worker
    env = make_env(RunConfig(task=task, task_options=task_options))
    facts = tuple(fact for fact in env.task.EPISODE_FACTS if not fact.success)
    configs = {agent: RunConfig(task=task, agent=agent,
                                preset=presets.get(agent, "default"),
                                agent_options=dict(agent_options.get(agent, {})),
                                task_options=dict(task_options))
               for agent in AGENTS if agent in agents or agent in presets or agent in agent_options}
    for config in configs.values():  # and bad learner fields too, of every learner given
        if config.agent not in BASELINES:  # a baseline is the library's, no registered learner
            config.validate()
    return [Job(dataclasses.replace(configs[agent], seed=seed), env_steps,
                Path(out) / "runs" / f"{agent}-seed{seed}", facts)
            for agent in sorted(agents, key=lambda a: a not in BASELINES) for seed in seeds]


def run_actor_critics(jobs: list[Job], workers: int) -> list[RunLog]:
    """The chaotic learner and the noise baseline on the sweep's runner (`run_sweep`): each
    job an ordinary run directory, a finished one skipped, an interrupted one resumed; a
    failed run stops the comparison with its reason."""
    from chaos_mj.experiments.sweep import Job as SweepJob
    from chaos_mj.experiments.sweep import run_sweep

    if not jobs:
        return []
    runs = [SweepJob(run_config(job), job.run_dir.resolve(), label=f"{job.agent} seed {job.seed}")
            for job in jobs]
    outcomes = run_sweep(runs, workers=workers, progress=False,
                         log=lambda line: print(f"  {line}", flush=True))
    failed = [f"{run.label}: {outcome.reason or outcome.status}"
              for run, outcome in zip(runs, outcomes) if not outcome.ok]
    if failed:
        raise RunsFailed(f"{len(failed)} of {len(runs)} runs failed (see above); the first: "
                         f"{failed[0]}")
    return [actor_critic_log(job) for job in jobs]


def actor_critic_log(job: Job) -> RunLog:
    """A finished actor-critic run's episodes (cut at the budget, also in episodes.csv) and
    its training wall time (all its sessions, from timing.json)."""
    import json

    from chaos_mj.training.run_dir import RunDirectory

    run = RunDirectory(job.run_dir)
    metrics = run.read_metrics()
    # The task's success fact, as the run recorded it.
    successes = success_flags(metrics, run.success_column())
    rows = [{"episode": row["episode"], "steps": row["steps"], SUCCESS: succeeded,
             "env_steps": row["env_steps"],
             **{fact.column: int(row[fact.column]) for fact in job.facts}}
            for row, succeeded in zip(metrics, successes)]
    episodes = [row for row in rows if row["env_steps"] <= job.env_steps]
    write_episodes(job.run_dir / "episodes.csv", episodes, job.facts)
    sessions = json.loads((job.run_dir / "timing.json").read_text())["sessions"]
    return RunLog(job, episodes, sum(s["wall_seconds"] for s in sessions))


def run_baseline(job: Job) -> list[dict]:
    """The job's baseline (PPO, RecurrentPPO) on the Gymnasium environment, with the
    library's defaults; every episode logged."""
    import importlib

    import torch
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.utils import set_random_seed

    from chaos_mj import tasks
    from chaos_mj.training import seeds_for

    torch.set_num_threads(1)  # one core per run: the runs are the parallelism
    agent_seed, task_seed = seeds_for(job.seed)
    # The task's generator seeded at construction as in the actor-critics' runs (the vector
    # env is never reset with a seed), so episode k starts from the same layout.
    env = gymnasium.make(tasks.GYM_ENV_ID, task=job.config.task, seed=task_seed,
                         **job.config.task_options)
    env = gymnasium.wrappers.RescaleAction(env, -1.0, 1.0)
    log = EpisodeEnds(env, job.facts)
    env = Monitor(log)
    set_random_seed(agent_seed % 2**32)
    baseline = BASELINES[job.agent]
    algorithm = getattr(importlib.import_module(baseline.module), baseline.algorithm)
    model = algorithm(baseline.policy, env, verbose=0, device="cpu")
    model.learn(total_timesteps=job.env_steps)
    lengths = env.get_episode_lengths()
    return [{"episode": i + 1, "steps": steps, SUCCESS: success, "env_steps": total, **facts}
            for i, (steps, success, facts, total) in enumerate(
                zip(lengths, log.successes, log.facts, np.cumsum(lengths).tolist()))]


class EpisodeEnds(gymnasium.Wrapper):
    """Records, for every finished episode, the task's success fact at its end (a variant
    also terminates when its robot tips over, so termination alone is not success): the
    environment's ``info["is_success"]`` (`chaos_mj.tasks.gym_env`); and ``facts``, the
    task's other facts as a run's metrics.csv counts them (`chaos_mj.training.episode`): a
    counted fact as the steps on which it held, the others as their value after the last
    step, from each step's ``info["step_facts"]``."""

    def __init__(self, env: gymnasium.Env, facts: tuple = ()):
        super().__init__(env)
        self.fact_specs = facts
        self.successes: list[bool] = []
        self.facts: list[dict] = []
        self._counts = dict.fromkeys((fact.column for fact in facts), 0)

    def reset(self, **kwargs):
        self._counts = dict.fromkeys(self._counts, 0)
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        held = info["step_facts"] if self.fact_specs else {}
        for fact in self.fact_specs:
            if fact.counted:
                self._counts[fact.column] += held[fact.column]
        if terminated or truncated:
            self.successes.append(bool(info.get("is_success", False)))
            self.facts.append({fact.column: int(self._counts[fact.column] if fact.counted
                                                else held[fact.column])
                               for fact in self.fact_specs})
        return obs, reward, terminated, truncated, info


def run_job(job: Job) -> RunLog:
    """Run one baseline job in this process; the episodes are cut at the budget."""
    from chaos_mj.training.run_lock import RunLock

    job.run_dir.mkdir(parents=True, exist_ok=True)
    with RunLock(job.run_dir):  # one writer, as in the actor-critics' run directories
        start = time.perf_counter()
        episodes = run_baseline(job)
        wall = time.perf_counter() - start
        episodes = [row for row in episodes if row["env_steps"] <= job.env_steps]
        write_episodes(job.run_dir / "episodes.csv", episodes, job.facts)
    print(f"  done: {job.agent} seed {job.seed}: {len(episodes)} episodes in {wall:.0f} s",
          flush=True)
    return RunLog(job, episodes, wall)


def write_episodes(path: Path, episodes: list[dict], facts: tuple = ()) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=(*EPISODE_COLUMNS, *(fact.column for fact in facts)))
        writer.writeheader()
        writer.writerows({**row, SUCCESS: int(row[SUCCESS])} for row in episodes)


def run_all(jobs: list[Job], workers: int) -> list[RunLog]:
    """Every job, `workers` at a time: the baselines first (the slowest), then the
    actor-critics on the sweep's runner. Logs in job order."""
    logs = run_baseline_jobs([job for job in jobs if job.is_baseline], workers) + run_actor_critics(
        [job for job in jobs if not job.is_baseline], workers)
    by_dir = {log.job.run_dir: log for log in logs}  # one run directory per job
    return [by_dir[job.run_dir] for job in jobs]


def run_baseline_jobs(jobs: list[Job], workers: int) -> list[RunLog]:
    """The baselines in their own process pool: each is the library's, not a chaos_mj run directory
    (no RunConfig, checkpoints or metrics.csv), so the sweep's runner cannot run it; each
    run starts afresh. Spawned processes (torch stays per process); a pool that fails
    loudly: a worker that dies raises BrokenProcessPool instead of hanging; one whose
    driver dies ends too (`parent_death`)."""
    if not jobs:
        return []
    if workers == 1:
        return [run_job(job) for job in jobs]
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(
            min(workers, len(jobs)), mp_context=context,
            initializer=parent_death.end_with_parent, initargs=(os.getpid(),)) as pool:
        return list(pool.map(run_job, jobs))


# ---------------------------------------------------------------------------- metrics

running_mean = trailing_mean
"""Mean over the last `window` values (fewer at the start): the sweep's `trailing_mean`."""


def steps_to_success(episodes: list[dict]) -> int | None:
    """Env steps at the first episode whose last-100 success rate is >= 0.9 (None: never):
    `episodes_to_success`'s env steps (rows without an episode number count from 1)."""
    milestone = episodes_to_success([{"episode": i + 1, **row} for i, row in enumerate(episodes)],
                                    SUCCESS)
    return None if milestone is None else milestone.env_steps


def summarize_run(log: RunLog) -> dict:
    """A run's row of compare.csv: its metrics, then each task fact's mean over the last
    `WINDOW` episodes (``<column>_last100``: a share of the episodes, or steps per episode)."""
    success, steps = final_stats(log.episodes, SUCCESS)
    recent = log.episodes[-WINDOW:]
    facts = {fact_key(fact): float(np.mean([row[fact.column] for row in recent])) if recent
             else float("nan") for fact in log.job.facts}
    return {
        "agent": log.job.agent, "seed": log.job.seed, "episodes": len(log.episodes),
        "env_steps": log.episodes[-1]["env_steps"] if log.episodes else 0,
        "success_last100": float("nan") if success is None else success,
        "steps_last100": float("nan") if steps is None else steps,
        "env_steps_to_0.9": steps_to_success(log.episodes),
        "wall_time_s": round(log.wall_time, 1),
        "wall_ms_per_env_step": (round(1000.0 * log.wall_time / log.episodes[-1]["env_steps"], 3)
                                 if log.episodes else float("nan")),
        **facts,
    }


def fact_key(fact) -> str:
    """A fact's column in compare.csv."""
    return f"{fact.column}_last{WINDOW}"


def fact_header(fact) -> str:
    """A fact's column in the tables: its label, and what its number is."""
    return f"{fact.label} ({'steps' if fact.counted else 'share'}, last {WINDOW})"


def fact_cell(value: float, fact) -> str:
    return f"{value:.0f}" if fact.counted else f"{value:.2f}"


def summarize_agent(rows: list[dict], facts: tuple = ()) -> dict:
    """Mean +- sd over seeds (the task's facts too); steps to 0.9 as the median over the
    seeds that got there."""
    def mean_sd(key, digits):
        values = np.array([row[key] for row in rows], dtype=float)
        return f"{values.mean():.{digits}f} ± {values.std():.{digits}f}"

    reached = sorted(row["env_steps_to_0.9"] for row in rows if row["env_steps_to_0.9"] is not None)
    to_target = (f"{int(np.median(reached)):,} ({len(reached)}/{len(rows)} seeds)" if reached
                 else f"not reached (0/{len(rows)} seeds)")
    return {"agent": rows[0]["agent"], "success_last100": mean_sd("success_last100", 2),
            "steps_last100": mean_sd("steps_last100", 0), "env_steps_to_0.9": to_target,
            "wall_time_s": mean_sd("wall_time_s", 0),
            "wall_ms_per_env_step": mean_sd("wall_ms_per_env_step", 2),
            **{fact_key(fact): mean_sd(fact_key(fact), 0 if fact.counted else 2) for fact in facts}}


# ---------------------------------------------------------------------------- output

RUN_COLUMNS = ("agent", "seed", "episodes", "env_steps", "success_last100", "steps_last100",
               "env_steps_to_0.9", "wall_time_s", "wall_ms_per_env_step")
SUMMARY_HEADER = ("learner", "success (last 100)", "steps to goal (last 100)",
                  "env steps to 100-ep success 0.9 (median)", "wall time per run (s)",
                  "wall time per env step (ms)")


def markdown_table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def report(runs: list[dict], env_steps: int, command: str, setting: str = "",
           task: str = "reach_avoid", facts: tuple = ()) -> str:
    """compare.md: per learner (mean +- sd over seeds), then per run; `facts` (the jobs'
    `Job.facts`) add a column each, after the steps."""
    agents = [agent for agent in AGENTS if any(row["agent"] == agent for row in runs)]
    summary = [summarize_agent([row for row in runs if row["agent"] == agent], facts)
               for agent in agents]
    per_run = [[row["agent"], row["seed"], row["episodes"], f"{row['env_steps']:,}",
                f"{row['success_last100']:.2f}", f"{row['steps_last100']:.0f}",
                *(fact_cell(row[fact_key(fact)], fact) for fact in facts),
                "—" if row["env_steps_to_0.9"] is None else f"{row['env_steps_to_0.9']:,}",
                f"{row['wall_time_s']:.0f}", f"{row['wall_ms_per_env_step']:.2f}"]
               for row in runs]
    fact_headers = [fact_header(fact) for fact in facts]
    return "\n\n".join([
        f"# {task}: {env_steps:,} environment steps per run",
        f"`{command}`" + (f"\n\n{setting}" if setting else ""),
        markdown_table((*SUMMARY_HEADER[:3], *fact_headers, *SUMMARY_HEADER[3:]),
                       [[LABELS[s["agent"]], s["success_last100"], s["steps_last100"],
                         *(s[fact_key(fact)] for fact in facts),
                         s["env_steps_to_0.9"], s["wall_time_s"], s["wall_ms_per_env_step"]]
                        for s in summary]),
        "Per run:",
        markdown_table(("learner", "seed", "episodes", "env steps", "success (last 100)",
                        "steps (last 100)", *fact_headers, "env steps to 0.9", "wall time (s)",
                        "wall time per env step (ms)"),
                       per_run),
        "Steps to goal count a failed episode as its full length (the task's time limit). "
        "Mean ± sd over seeds; env steps to 0.9: the median over the seeds that got there.",
    ]) + "\n"


def write_csv(path: Path, runs: list[dict], facts: tuple = ()) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=(*RUN_COLUMNS, *map(fact_key, facts)))
        writer.writeheader()
        writer.writerows({**row, "env_steps_to_0.9": "" if row["env_steps_to_0.9"] is None
                          else row["env_steps_to_0.9"]} for row in runs)


def plot_curves(path: Path, logs: list[RunLog], env_steps: int, task: str = "reach_avoid") -> None:
    """Steps to goal (100-episode mean) against env steps: each seed thin, seed mean bold."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.8))
    grid = np.linspace(0, env_steps, 200)
    for agent in AGENTS:
        runs = [log for log in logs if log.job.agent == agent and log.episodes]
        if not runs:
            continue
        curves = []
        for log in runs:
            x = np.array([row["env_steps"] for row in log.episodes])
            y = running_mean(np.array([row["steps"] for row in log.episodes]))
            ax.plot(x, y, color=COLORS[agent], lw=0.6, alpha=0.35)
            curve = np.interp(grid, x, y, left=np.nan, right=np.nan)
            curve[grid > x[-1]] = np.nan
            curves.append(curve)
        with warnings.catch_warnings():  # columns where every seed is past its end
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(np.array(curves), axis=0)
        ax.plot(grid, mean, color=COLORS[agent], lw=2.0, label=f"{LABELS[agent]} ({len(runs)} seeds)")
    ax.set_xlabel("environment steps")
    ax.set_ylabel(f"steps to goal ({WINDOW}-episode mean)")
    ax.set_title(f"{task}: learning curves (thin: seeds, bold: mean over seeds)")
    ax.set_xlim(0, env_steps)
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ---------------------------------------------------------------------------- a comparison

def setting_text(jobs: list[Job], workers: int) -> str:
    """The learners' settings and the parallelism, as the report states them."""
    settings = {}
    for job in jobs:
        if job.is_baseline:
            settings[job.agent] = BASELINES[job.agent].setting
        else:
            settings[job.agent] = f"{job.agent} preset `{job.config.preset}`" + "".join(
                f", {name}={value}" for name, value in job.config.agent_options.items())
    text = ", ".join(settings[agent] for agent in AGENTS if agent in settings)
    return (text[:1].upper() + text[1:]  # not str.capitalize, which lowercases "PPO"
            + f". Wall time: {workers} runs at a time on {os.cpu_count()} cores.")


def run_comparison(jobs: list[Job], out: Path, workers: int, command: str) -> str:
    """Run every job (`run_all`) and write OUT/compare.md (returned), compare.csv and
    compare.png; `command` is the command line the report names. Failed runs raise
    `RunsFailed` before any table is written."""
    import importlib.util

    for agent in dict.fromkeys(job.agent for job in jobs if job.is_baseline):
        module = BASELINES[agent].module
        if importlib.util.find_spec(module) is None:
            raise UserError(f"{agent} needs {module}: {INSTALL}; or pass --agents "
                            "without it, e.g. chaotic,noise")
    env_steps = jobs[0].env_steps
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"{len(jobs)} runs of {env_steps:,} env steps on {workers} processes")
    logs = run_all(jobs, workers)
    logs.sort(key=lambda log: (AGENTS.index(log.job.agent), log.job.seed))
    runs = [summarize_run(log) for log in logs]
    task = jobs[0].config.task
    facts = jobs[0].facts  # one task and its options for every job
    text = report(runs, env_steps, command, setting_text(jobs, workers), task, facts)
    (out / "compare.md").write_text(text)
    write_csv(out / "compare.csv", runs, facts)
    plot_curves(out / "compare.png", logs, env_steps, task)
    return text
