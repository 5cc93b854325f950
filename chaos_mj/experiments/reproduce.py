"""The paper's Fig. 6 and claims, from scratch, in one call (``chaos-mj reproduce``).

For every seed (in parallel, one process each): train `--episodes` episodes measuring the
Lyapunov exponent every `--lyapunov-every` episodes; then change the environment (`--change`,
default obstacle_radius=3.0) and keep training the same agent for `--change-episodes`; then
roll out the saved checkpoints on fixed layouts. Finally draw the figures and write
OUT/report.md. Layout of OUT:

    report.md                     claims, verdicts and numbers, figures embedded
    learning_curve.png  exploration.png  lyapunov.png  trajectories_seed<N>.png
    runs/seed<N>/learn/           a normal run directory (+ lyapunov.csv)
    runs/seed<N>/change/          the continuation in the changed environment
    runs/seed<N>/trajectories.json

Everything is built in OUT.partial and moved to OUT only once complete, so a failed or
interrupted reproduction never destroys an earlier one. Each worker prints a progress line
every tenth of a phase (`Progress`), e.g. ``seed 0 learn: 600/3000 episodes, success 0.42
(last 300), ETA 6.1 min``.
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import os
import shutil
import sys
import time
from pathlib import Path

from chaos_mj.errors import UserError

DEFAULT_CHANGE = {"obstacle_radius": 3.0}
"""Why not move the goal: the sensors are egocentric and see no walls, so a moved goal looks
like the old task from everywhere; a bigger obstacle changes both what the robot sees and
where it collides, so the old policy must be changed."""


# ---------------------------------------------------------------------------- progress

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
    facts = getattr(task, "EPISODE_FACTS", ())
    return next((i for i, fact in enumerate(facts) if len(fact) > 3 and fact[3]), None)


# ---------------------------------------------------------------------------- one seed

@dataclasses.dataclass
class SeedJob:
    learn: object
    """RunConfig of the learning phase."""
    change: object
    """RunConfig of the phase after the environment change."""
    seed_dir: Path
    figure_dir: Path
    lyapunov_every: int


def reproduce_seed(job: SeedJob) -> dict:
    """Both training phases and the trajectory rollouts of one seed; returns wall times."""
    from chaos_mj.analysis.closed_loop import LyapunovMonitor
    from chaos_mj.training import start_from, train

    seed = job.learn.seed
    learn_dir, change_dir = job.seed_dir / "learn", job.seed_dir / "change"
    start = time.perf_counter()
    print(f"seed {seed}: learning, {job.learn.episodes} episodes", flush=True)
    train(job.learn, learn_dir, progress=False,
          hooks=(LyapunovMonitor(job.learn, job.lyapunov_every),
                 Progress(f"seed {seed} learn", job.learn.episodes)))
    learned = time.perf_counter()
    print(f"seed {seed}: learned in {learned - start:.0f} s; environment changed, "
          f"{job.change.episodes} more episodes", flush=True)
    start_from(learn_dir, change_dir, job.change,
               hooks=(LyapunovMonitor(job.change, job.lyapunov_every),
                      Progress(f"seed {seed} change", job.change.episodes)))
    changed = time.perf_counter()
    print(f"seed {seed} trajectories: rolling out the checkpoints on fixed layouts",
          flush=True)
    figure = _trajectories(seed, learn_dir, change_dir, job.seed_dir, job.figure_dir)
    done = time.perf_counter()
    print(f"seed {seed}: done in {done - start:.0f} s", flush=True)
    return {"seed": seed, "learn_s": learned - start, "change_s": changed - learned,
            "trajectories_s": done - changed, "trajectory_figure": figure}


def _trajectories(seed, learn_dir, change_dir, seed_dir, figure_dir) -> str:
    """Roll out the checkpoints before/middle/after learning and before/after re-learning."""
    from chaos_mj.analysis import closed_loop as analysis, trajectories as rollouts_module
    from chaos_mj.training import checkpoints as checkpoint
    from chaos_mj.viz import plots as figures
    from chaos_mj.viz import report

    learn_eps = checkpoint.episodes_saved(learn_dir / "checkpoints")
    change_eps = checkpoint.episodes_saved(change_dir / "checkpoints")
    last = learn_eps[-1]
    middle = [e for e in learn_eps if 0 < e < last]
    picks = [("before", learn_dir, learn_eps[0], f"before learning\nep {learn_eps[0]}")]
    if middle:
        m = min(middle, key=lambda e: abs(e - last / 2))
        picks.append(("middle", learn_dir, m, f"learning\nep {m}"))
    picks += [("after", learn_dir, last, f"after learning\nep {last}"),
              ("change_start", change_dir, 0, f"changed env.\nep {last} + 0"),
              ("change_end", change_dir, change_eps[-1],
               f"re-learned\nep {last} + {change_eps[-1]}")]
    summaries, panels = {}, []
    for key, run_dir, episode, label in picks:
        path = run_dir / "checkpoints" / f"ep{episode:06d}.npz"
        _, rollouts = rollouts_module.checkpoint_trajectories(path)
        summaries[key] = {"episode": episode, **rollouts_module.summarise_trajectories(rollouts)}
        panels.append((label, rollouts))
    (seed_dir / report.TRAJECTORIES_JSON).write_text(json.dumps(summaries, indent=2) + "\n")
    name = f"trajectories_seed{seed}.png"
    figures.trajectories(panels, figure_dir / name,
                         title=f"seed {seed}: trajectories on fixed layouts (Fig. 6b, 6c), "
                               "robot frame, learn=False")
    return name


# ---------------------------------------------------------------------------- the command

@dataclasses.dataclass(frozen=True)
class ReproduceSettings:
    """What `reproduce` runs (the defaults are `chaos-mj reproduce`'s)."""

    seeds: tuple[int, ...] = (0, 1)
    """Run seeds, trained in parallel."""
    episodes: int = 3000
    """Learning episodes per seed."""
    change_episodes: int = 1000
    """Episodes of the same agent after the environment change."""
    change: dict = dataclasses.field(default_factory=lambda: dict(DEFAULT_CHANGE))
    """Task options of the changed environment (on top of `task_options`)."""
    task_options: dict = dataclasses.field(default_factory=dict)
    """Task options of both phases."""
    agent: str = "chaotic"
    """Learner name."""
    preset: str = "default"
    """Learner preset."""
    agent_options: dict = dataclasses.field(default_factory=dict)
    """Overrides of the preset's fields."""
    lyapunov_every: int = 50
    """Episodes between Lyapunov measurements."""
    out: Path = Path("reproduction")
    """Output directory."""
    workers: int = 2
    """Seeds run at once."""
    overwrite: bool = False
    """Replace OUT's previous report (only once the new one is complete)."""


def _jobs(args: ReproduceSettings, staging: Path) -> list[SeedJob]:
    from chaos_mj.analysis.closed_loop import LyapunovSettings
    from chaos_mj.training import RunConfig, make_env

    if args.episodes < 1:
        raise UserError(f"--episodes must be a positive integer, got {args.episodes}")
    if args.change_episodes < 1:
        raise UserError(f"--change-episodes must be a positive integer, got {args.change_episodes}")
    if args.workers < 1:
        raise UserError(f"--workers must be a positive integer, got {args.workers}")
    if args.lyapunov_every < 1:
        raise UserError(f"--lyapunov-every must be a positive integer, got {args.lyapunov_every}")
    if len(set(args.seeds)) != len(args.seeds) or min(args.seeds) < 0:
        raise UserError(f"--seeds must be distinct non-negative integers, got {args.seeds}")
    task_options, change, agent_options = args.task_options, args.change, args.agent_options
    jobs = []
    for seed in args.seeds:
        common = dict(agent=args.agent, preset=args.preset, agent_options=agent_options, seed=seed)
        learn = RunConfig(task_options=task_options, episodes=args.episodes,
                          checkpoint_every=_checkpoint_every(args.episodes), **common).validate()
        changed = RunConfig(task_options={**task_options, **change},
                            episodes=args.change_episodes,
                            checkpoint_every=_checkpoint_every(args.change_episodes),
                            **common).validate()
        jobs.append(SeedJob(learn, changed, staging / "runs" / f"seed{seed}", staging,
                            args.lyapunov_every))
    for config in (jobs[0].learn, jobs[0].change):  # bad task options fail here, not in a worker
        LyapunovSettings().validate(make_env(config).task.config.time_limit_steps)
    return jobs


def _checkpoint_every(episodes: int) -> int:
    """250, or half the run when shorter (the trajectory plots need a middle checkpoint)."""
    return max(1, min(250, episodes // 2))


def _check_out_dir(out: Path, overwrite: bool) -> None:
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} is a file, not a directory")
    if (out / "report.md").exists():
        if not overwrite:
            raise UserError(f"{out} already holds a report; pass --overwrite to replace it "
                            "(the old one stays until the new one is complete)")
    elif out.is_dir() and any(out.iterdir()):
        raise UserError(f"{out} holds other files and no report; choose a new or empty directory")


def _publish(staging: Path, out: Path) -> None:
    """Move the finished reproduction into place, then drop the previous one."""
    old = out.with_name(out.name + ".old")
    shutil.rmtree(old, ignore_errors=True)
    if out.exists():
        os.replace(out, old)
    os.replace(staging, out)
    shutil.rmtree(old, ignore_errors=True)


def reproduce(args: ReproduceSettings) -> Path:
    """Run the whole reproduction; returns the path of the finished report."""
    from chaos_mj.viz import report

    out = Path(args.out)
    _check_out_dir(out, args.overwrite)
    staging = out.with_name(out.name + ".partial")
    jobs = _jobs(args, staging)
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    start = time.perf_counter()
    try:
        workers = min(args.workers, len(jobs))
        print(f"reproducing {len(jobs)} seed{'s' if len(jobs) > 1 else ''} on {workers} "
              f"worker{'s' if workers > 1 else ''}: {args.episodes} learning + "
              f"{args.change_episodes} changed-environment episodes each; a progress line "
              "every tenth of a phase", flush=True)
        if workers == 1:
            results = [reproduce_seed(job) for job in jobs]
        else:
            with multiprocessing.get_context("spawn").Pool(workers) as pool:
                results = pool.map(reproduce_seed, jobs, chunksize=1)
        print("all seeds done: drawing the figures and writing the report", flush=True)
        figures = _summary_figures(jobs, staging)
        evidence = [report.read_seed(job.learn.seed, job.seed_dir) for job in jobs]
        claims = report.evaluate(evidence, figures)
        setup = _setup(args, jobs, results, time.perf_counter() - start)
        (staging / "report.md").write_text(report.render(claims, setup, figures))
        (staging / "timing.json").write_text(json.dumps(
            {"wall_seconds": round(time.perf_counter() - start, 1), "seeds": results},
            indent=2) + "\n")
    except BaseException:
        print(f"reproduction stopped: its partial results are in {staging}; "
              f"{out} is unchanged", file=sys.stderr)
        raise
    _publish(staging, out)
    n = len(jobs)
    print(f"{out / 'report.md'}: " + "; ".join(f"{c.key} {c.held}/{n}" for c in claims)
          + f" ({(time.perf_counter() - start) / 60:.1f} min)")
    return out / "report.md"


def _summary_figures(jobs: list[SeedJob], out: Path) -> dict[str, str]:
    """Learning curve, exploration and Lyapunov figures of all seeds, both phases end to end."""
    from chaos_mj.viz import plots as figures
    from chaos_mj.analysis.closed_loop import read_lyapunov
    from chaos_mj.training import read_metrics
    from chaos_mj.training.run_dir import RunDirectory

    series = []
    for job in jobs:
        offset = job.learn.episodes
        learn_dir, change_dir = job.seed_dir / "learn", job.seed_dir / "change"
        metrics = read_metrics(learn_dir) + [
            {**r, "episode": r["episode"] + offset} for r in read_metrics(change_dir)]
        lyapunov = read_lyapunov(learn_dir) + [
            {**r, "episode": r["episode"] + offset} for r in read_lyapunov(change_dir)]
        series.append(figures.Series(f"seed {job.learn.seed}", metrics, lyapunov, offset))
    success = RunDirectory(jobs[0].seed_dir / "learn").success_column()
    paths = {"learning_curve": figures.learning_curves(series, out / "learning_curve.png",
                                                       success_column=success),
             "exploration": figures.exploration(series, out / "exploration.png"),
             "lyapunov": figures.lyapunov(series, out / "lyapunov.png")}
    named = {key: path.name for key, path in paths.items()}
    named["trajectories"] = f"trajectories_seed{jobs[0].learn.seed}.png"
    return named


def _setup(args, jobs, results, wall: float) -> dict:
    from chaos_mj.analysis.closed_loop import LyapunovSettings

    def options(d):
        return ", ".join(f"{k}={json.dumps(v)}" for k, v in d.items())

    change = {k: v for k, v in jobs[0].change.task_options.items()
              if jobs[0].learn.task_options.get(k) != v}
    command = ["chaos-mj reproduce", "--seeds", *map(str, args.seeds), "--episodes",
               str(args.episodes), "--change-episodes", str(args.change_episodes)]
    command += [f"--change {k}={json.dumps(v)}" for k, v in change.items()]
    command += [f"--task-option {k}={json.dumps(v)}" for k, v in jobs[0].learn.task_options.items()]
    command += [f"--set {k}={json.dumps(v)}" for k, v in args.agent_options.items()]
    command += ["--lyapunov-every", str(args.lyapunov_every), "--workers", str(args.workers)]
    return {"seeds": list(args.seeds), "episodes": args.episodes,
            "change_episodes": args.change_episodes, "change_text": options(change),
            "task_text": options(jobs[0].learn.task_options) or "the defaults",
            "agent": args.agent, "preset": args.preset,
            "agent_options": options(jobs[0].learn.agent_options),
            "wall_minutes": wall / 60, "workers": min(args.workers, len(jobs)),
            "command": " ".join(command), "lyapunov_every": args.lyapunov_every,
            "lyapunov": dataclasses.asdict(LyapunovSettings()),
            "trajectory_figures": [r["trajectory_figure"] for r in results]}
