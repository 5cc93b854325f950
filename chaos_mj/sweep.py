"""Sweeps: a grid of training runs (configurations x seeds), run in parallel and aggregated.

A sweep is a list of *configurations* (learner, preset, learner options, task options,
episodes) crossed with seeds; each (configuration, seed) is one ordinary run directory, so
it can be resumed, plotted and rendered like any other. Layout of OUT:

    sweep.json                        the expanded grid (itself a valid ``--config`` file)
    summary.csv  summary.md           per configuration: final success and steps (mean and
                                      95 % bootstrap CI over seeds), episodes and env steps
                                      to 100-episode success 0.9, fraction of seeds reaching it
    runs.csv                          the same numbers per run, and why a failed run failed
    curves.png                        mean steps to goal per configuration, CI band
    runs/<configuration>/seed<N>/     a normal run directory (+ a small ``progress`` file)

The pieces are independent so that other drivers can reuse them: `expand` (grid ->
`Sweep`), `run_sweep` (a list of `Job`s -> `Outcome`s, on the local or the Ray backend;
`run_one` is the code both backends run), `episodes_to_success`, `bootstrap_ci` and
`aggregate` (run directories -> summary files).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import hashlib
import itertools
import json
import logging
import multiprocessing
import os
import re
import shutil
import socket
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any, Callable, Iterator, NamedTuple

import numpy as np

from chaos_mj.errors import UserError
from chaos_mj.train import RunConfig, read_metrics, read_run_config, train

WINDOW = 100
"""Episodes in the trailing window of "final" numbers and of the success-rate target."""
SUCCESS_TARGET = 0.9
"""Trailing-window success rate that counts as "learned"."""
BOOTSTRAP_RESAMPLES = 10_000
BOOTSTRAP_SEED = 0
"""Fixed, so that a summary is a pure function of the metrics (identical on every re-run)."""
PROGRESS_FILE = "progress"
"""Episodes done so far, written into the run directory by `run_one` (never metrics.csv)."""
PROGRESS_EVERY = 10
POLL_SECONDS = 0.5
"""How often the driver refreshes the progress bar while runs are in flight."""
BACKENDS = ("local", "ray")

# ============================================================================ the grid

CONFIG_FIELDS = ("agent", "preset", "episodes", "agent_options", "task_options")
OPTION_FIELDS = ("agent_options", "task_options")
SWEEP_FIELDS = ("task", "seeds", "checkpoint_every")
GRID_FIELDS = ("agent", "preset", "agent_options", "task_options")


@dataclasses.dataclass
class Configuration:
    """One point of the grid: everything of a run but its seed."""

    agent: str = "chaotic"
    """Learner, a key of `chaos_mj.agents.AGENTS`."""
    preset: str = "default"
    """Named preset of the learner's config."""
    episodes: int = 5000
    """Episodes per run (raising it later resumes the finished runs)."""
    agent_options: dict = dataclasses.field(default_factory=dict)
    """Overrides of the preset's fields."""
    task_options: dict = dataclasses.field(default_factory=dict)
    """Options passed to the task."""
    label: str = ""
    """Name in the summary and the figure's legend (default: the values that vary)."""

    def run_config(self, seed: int, task: str, checkpoint_every: int) -> RunConfig:
        return RunConfig(task=task, task_options=dict(self.task_options), agent=self.agent,
                         preset=self.preset, agent_options=dict(self.agent_options), seed=seed,
                         episodes=self.episodes, checkpoint_every=checkpoint_every)

    def dir_name(self, task: str) -> str:
        """agent-preset[-options]-hash: readable, and a function of this configuration alone
        (not of the rest of the grid), so adding configurations never renames runs. Episodes
        and label are left out: raising the episodes continues the same runs."""
        identity = {"task": task, "agent": self.agent, "preset": self.preset,
                    "agent_options": self.agent_options, "task_options": self.task_options}
        digest = hashlib.sha1(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:8]
        options = "_".join(f"{k}={_compact(v)}" for k, v in sorted(_flat_options(self).items()))
        slug = re.sub(r"[^A-Za-z0-9.=+-]+", "_", options).strip("_")
        parts = [self.agent, self.preset] + ([slug] if slug and len(slug) <= 80 else [])
        return "-".join(parts + [digest])

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclasses.dataclass
class Sweep:
    """An expanded grid: configurations x seeds, on one task."""

    configurations: list[Configuration]
    """In grid order; each is crossed with every seed."""
    seeds: list[int] = dataclasses.field(default_factory=lambda: [0])
    """Run seeds (distinct, >= 0)."""
    task: str = "reach_avoid"
    """Task name in the `tasks` registry."""
    checkpoint_every: int = 250
    """Episodes between checkpoints: how much an interrupted run loses."""

    def validate(self) -> "Sweep":
        """Refuse bad seeds, duplicate configurations and bad learner options up front
        (task options are checked by each run: a bad one fails that run only)."""
        if not isinstance(self.seeds, list) or not self.seeds or any(
                isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in self.seeds):
            raise UserError(f"seeds must be non-negative integers, got {self.seeds!r}")
        if len(set(self.seeds)) != len(self.seeds):
            raise UserError(f"seeds must be distinct, got {self.seeds}")
        if not self.configurations:
            raise UserError("the sweep has no configurations")
        for configuration in self.configurations:
            configuration.run_config(self.seeds[0], self.task, self.checkpoint_every).validate()
        _refuse_duplicates([c.dir_name(self.task) for c in self.configurations],
                           "run directory (they differ only in episodes or label)")
        _refuse_duplicates([c.label for c in self.configurations], "label")
        return self

    def jobs(self, out: str | os.PathLike) -> list["Job"]:
        """One job per (configuration, seed); run directories are absolute (Ray workers
        on other machines see the same paths on shared storage)."""
        root = Path(out).resolve() / "runs"
        return [Job(c.run_config(seed, self.task, self.checkpoint_every),
                    root / c.dir_name(self.task) / f"seed{seed}", label=f"{c.label} seed {seed}")
                for c in self.configurations for seed in self.seeds]

    def to_dict(self) -> dict[str, Any]:
        """The explicit form: loading it with `expand` gives this sweep back."""
        return {"task": self.task, "seeds": list(self.seeds),
                "checkpoint_every": self.checkpoint_every,
                "configs": [c.to_dict() for c in self.configurations],
                "runs": {c.label: f"runs/{c.dir_name(self.task)}" for c in self.configurations}}


def _refuse_duplicates(names: list[str], what: str) -> None:
    seen = set()
    for name in names:
        if name in seen:
            raise UserError(f"two configurations have the same {what} {name!r}")
        seen.add(name)


def _compact(value) -> str:
    return json.dumps(value, separators=(",", ":")) if not isinstance(value, str) else value


def _flat_options(c: Configuration) -> dict[str, Any]:
    return {**c.agent_options, **c.task_options}


# ---------------------------------------------------------------------------- expansion

def expand(data: dict) -> Sweep:
    """The sweep of a JSON-style mapping (the file form; the CLI flags build the same).

    Top level: ``seeds``, ``task``, ``checkpoint_every`` and defaults of every configuration
    field (``agent``, ``preset``, ``episodes``, ``agent_options``, ``task_options``).
    ``configs``: an explicit list of configurations (each overriding the defaults; options
    are merged; ``label`` optional). ``grid``: lists whose product is crossed with every
    config: ``{"agent": [...], "preset": [...], "agent_options": {"actor_eta": [...]},
    "task_options": {...}}``. ``runs`` (written into sweep.json) is ignored.
    """
    _check_keys(data, SWEEP_FIELDS + CONFIG_FIELDS + ("configs", "grid", "runs"), "sweep")
    defaults = {k: data[k] for k in CONFIG_FIELDS if k in data}
    entries = data.get("configs") or [{}]
    if not isinstance(entries, list):
        raise UserError("sweep field configs must be a list of configurations")
    grid = _grid_combinations(data.get("grid", {}))
    configurations = [_configuration(defaults, entry, combo)
                      for entry in entries for combo in grid]
    _fill_labels(configurations)
    sweep = Sweep(configurations, seeds=data.get("seeds", [0]),
                  task=data.get("task", "reach_avoid"),
                  checkpoint_every=data.get("checkpoint_every", 250))
    return sweep.validate()


def _check_keys(data, valid: tuple[str, ...], what: str) -> None:
    if not isinstance(data, dict):
        raise UserError(f"a {what} must be a JSON object, got {type(data).__name__}")
    unknown = sorted(set(data) - set(valid))
    if unknown:
        raise UserError(f"unknown {what} field(s) {', '.join(unknown)}; "
                        f"valid fields: {', '.join(valid)}")


def _grid_combinations(grid: dict) -> list[tuple[dict, list[str]]]:
    """Every point of the grid's product: (fields to set, "name=value" label parts)."""
    _check_keys(grid, GRID_FIELDS, "grid")
    axes = []  # (field, option name or None, values)
    for field in GRID_FIELDS:
        spec = grid.get(field)
        if spec is None:
            continue
        if field in OPTION_FIELDS and not isinstance(spec, dict):
            raise UserError(f"grid field {field} must map option names to lists of values")
        named = spec.items() if field in OPTION_FIELDS else [(None, spec)]
        for name, values in named:
            if not isinstance(values, list) or not values:
                where = f"{field} {name}" if name else field
                raise UserError(f"grid {where} must be a non-empty list, got {values!r}")
            axes.append((field, name, values))
    values_of = {(field, name): values for field, name, values in axes}
    combos = []
    for values in itertools.product(*(axis[2] for axis in axes)):
        fields: dict[str, Any] = {}
        parts = []
        for (field, name, _), value in zip(axes, values):
            if name is None:
                fields[field] = value
            else:
                fields.setdefault(field, {})[name] = value
            if len(values_of[(field, name)]) > 1:  # a one-value axis names nothing
                parts.append(f"{name or field}={_compact(value)}")
        combos.append((fields, parts))
    return combos


def _configuration(defaults: dict, entry: dict, combo: tuple[dict, list[str]]) -> Configuration:
    """defaults < entry < grid point; option dicts are merged, other fields replaced."""
    _check_keys(entry, CONFIG_FIELDS + ("label",), "configuration")
    fields, parts = combo
    merged: dict[str, Any] = {"agent_options": {}, "task_options": {}}
    for layer in (defaults, entry, fields):
        for key, value in layer.items():
            if key in OPTION_FIELDS:
                if not isinstance(value, dict):
                    raise UserError(f"{key} must be a JSON object, got {value!r}")
                merged[key] = {**merged[key], **value}
            else:
                merged[key] = value
    label = merged.pop("label", "")
    # An explicit label names its config; the grid values it is crossed with are appended.
    merged["label"] = ", ".join([label, *parts]) if label else ""
    return Configuration(**merged)


def _fill_labels(configurations: list[Configuration]) -> None:
    """Unlabelled configurations are named by the fields whose values vary in the sweep."""
    flat = [{"agent": c.agent, "preset": c.preset, "episodes": c.episodes, **_flat_options(c)}
            for c in configurations]
    keys = list(dict.fromkeys(itertools.chain(*flat)))  # first-seen order
    varying = [k for k in keys if len({_compact(d.get(k)) for d in flat}) > 1]
    for c, d in zip(configurations, flat):
        if not c.label:
            parts = [f"{k}={_compact(d[k])}" for k in varying if k in d]
            c.label = ", ".join(parts) or f"{c.agent}/{c.preset}"


# ---------------------------------------------------------------------------- flag lists

def split_list(text: str) -> list[str]:
    """Split on commas outside brackets, braces and JSON strings: '[0,8],[1,2]' -> 2 items."""
    items, start, in_string, escaped = [], 0, False, False
    closing = {"]": "[", "}": "{"}
    stack: list[str] = []  # open brackets
    for i, ch in enumerate(text):
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
            continue
        if ch == '"':
            in_string = True
        elif ch in "[{":
            stack.append(ch)
        elif ch in closing:
            if not stack or stack.pop() != closing[ch]:
                raise UserError(f"unbalanced {ch!r} in {text!r}")
        elif ch == "," and not stack:
            items.append(text[start:i])
            start = i + 1
    if in_string or stack:
        raise UserError(f"unclosed {'string' if in_string else repr(stack[-1])} in {text!r}")
    items.append(text[start:])
    return [item.strip() for item in items]


def parse_list_assignments(items: list[str], what: str) -> dict[str, list]:
    """["a=1,2", "b=[0,8]"] -> {"a": [1, 2], "b": [[0, 8]]}: each comma-separated item is
    parsed like a single ``--set`` value (JSON, else a string)."""
    from chaos_mj.commands.train import parse_assignments

    out: dict[str, list] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise UserError(f"{what} must look like NAME=VALUE[,VALUE...], got {item!r}")
        if name in out:
            raise UserError(f"{what} {name} is given twice; list its values once: "
                            f"{name}=A,B")
        values = split_list(text)
        if any(v == "" for v in values):
            raise UserError(f"{what} {name} has an empty value in {text!r}")
        out[name] = [parse_assignments([f"{name}={v}"], what)[name] for v in values]
    return out


# ============================================================================ the runner

@dataclasses.dataclass
class Job:
    """One run for `run_sweep`: a config and the directory it trains in."""

    config: RunConfig
    """The run; its `episodes` is the target (a finished run with fewer is continued)."""
    run_dir: Path
    """Where it trains; must be the same path on every machine that may run it."""
    hooks: tuple = ()
    """Extra training hooks, hook(episode, agent, env, run_dir); picklable (they travel to
    the worker); they must not change the run's metrics."""
    label: str = ""
    """Name in the progress lines (default: the run directory)."""


@dataclasses.dataclass
class Outcome:
    """What became of one job."""

    run_dir: str
    """The job's run directory."""
    status: str
    """"trained" (new, finished now), "resumed" (continued from its last checkpoint and
    finished), "skipped" (already finished), "interrupted" or "failed"."""
    episodes: int = 0
    """Rows in its metrics.csv at the end."""
    success: float | None = None
    """Success rate over the last `WINDOW` episodes of its target (None: no episodes)."""
    steps: float | None = None
    """Mean steps to goal over the same episodes."""
    wall_seconds: float = 0.0
    """Time this job took in this sweep (0 when skipped)."""
    reason: str = ""
    """Why it failed, one line."""

    @property
    def ok(self) -> bool:
        return self.status in ("trained", "resumed", "skipped")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


class ProgressHook:
    """Training hook: the episode count, every few episodes, into RUN_DIR/progress.

    Atomic (write then rename), so the driver never reads half a number; a separate file,
    so metrics.csv stays byte-identical with and without a sweep."""

    def __init__(self, episodes: int, every: int = PROGRESS_EVERY):
        self.episodes, self.every = episodes, every

    def __call__(self, episode: int, agent, env, run_dir) -> None:
        if episode % self.every == 0 or episode == self.episodes:
            path = Path(run_dir) / PROGRESS_FILE
            tmp = path.with_name(path.name + ".tmp")
            tmp.write_text(f"{episode}\n")
            os.replace(tmp, path)


def run_one(config: RunConfig, run_dir: str | os.PathLike, hooks: tuple = ()) -> Outcome:
    """Bring one run to `config.episodes`: skip it if finished, resume it if it has a
    checkpoint, else start it. Never raises (a failure is an Outcome with a reason), so
    one bad run cannot stop a sweep. The same code on every backend."""
    run_dir = Path(run_dir)
    start = time.perf_counter()
    try:
        state = run_state(config, run_dir)
        if state == "finished":
            return _finished_outcome(config, run_dir, "skipped", 0.0)
        all_hooks = (ProgressHook(config.episodes), *hooks)
        if state == "partial":
            trim_torn_row(run_dir / "metrics.csv")
            result = train(None, run_dir, resume=True, progress=False, hooks=all_hooks,
                           episodes=config.episodes)
        else:
            result = train(config, run_dir, progress=False, hooks=all_hooks)
        wall = time.perf_counter() - start
        if result.stopped == "interrupted":
            return Outcome(str(run_dir), "interrupted", len(result.metrics), wall_seconds=wall)
        status = "resumed" if state == "partial" else "trained"
        return _finished_outcome(config, run_dir, status, wall)
    except Exception as exc:  # noqa: BLE001 (any failure is this run's, reported in the summary)
        return Outcome(str(run_dir), "failed", wall_seconds=time.perf_counter() - start,
                       reason=one_line(exc))


def run_state(config: RunConfig, run_dir: Path) -> str:
    """"finished", "partial" (has a checkpoint to resume from) or "new".

    Refuses (UserError) a directory holding a different run, so a sweep never mixes two
    configurations' episodes; episodes and checkpoint_every may differ (they do not change
    the metrics)."""
    if not (run_dir / "config.json").is_file():
        return "new"
    saved = read_run_config(run_dir).to_dict()
    wanted = config.to_dict()
    differs = [k for k in wanted if k not in ("episodes", "checkpoint_every")
               and saved[k] != wanted[k]]
    if differs:
        raise UserError(f"{run_dir} holds a different run ({', '.join(differs)} differ); "
                        "move it away or choose another --out")
    rows = complete_rows(run_dir / "metrics.csv")
    if rows >= config.episodes:
        return "finished"
    if any((run_dir / "checkpoints").glob("ep*.npz")):
        return "partial"
    if rows:
        raise UserError(f"{run_dir} has metrics but no checkpoint to resume from; move it away")
    # Killed between writing config.json and its first checkpoint: nothing to keep.
    shutil.rmtree(run_dir)
    return "new"


def trim_torn_row(path: Path) -> None:
    """Drop a last row cut off mid-line (a run killed while its buffer was being written):
    train() rewrites the table up to its checkpoint on resume, but cannot parse half a row."""
    with open(path, "rb+") as f:
        data = f.read()
        if data and not data.endswith(b"\n"):
            f.truncate(data.rfind(b"\n") + 1)


def complete_rows(path: Path) -> int:
    """Rows of a metrics table that end in a newline (a torn last row does not count);
    counted without parsing, so checking a large finished sweep stays quick."""
    try:
        return max(path.read_bytes().count(b"\n") - 1, 0)  # the header is not a row
    except FileNotFoundError:
        return 0


def _finished_outcome(config: RunConfig, run_dir: Path, status: str, wall: float) -> Outcome:
    rows = read_metrics(run_dir)
    success, steps = final_stats(rows[:config.episodes])
    return Outcome(str(run_dir), status, len(rows), success, steps, wall)


def one_line(exc: BaseException) -> str:
    """The first line of an error; the type too unless it is our own UserError."""
    text = (str(exc).strip().splitlines() or [""])[0]
    return text if isinstance(exc, UserError) else f"{type(exc).__name__}: {text}".rstrip(": ")


# ---------------------------------------------------------------------------- driver

def run_sweep(jobs: list[Job], *, backend: str = "local", workers: int | None = None,
              address: str | None = None, progress: bool = True,
              log: Callable[[str], None] | None = None) -> list[Outcome]:
    """Run every job (finished ones are skipped without starting a worker) and return
    their outcomes in job order.

    ``backend`` "local": a pool of ``workers`` processes (default: this machine's cores).
    "ray": Ray tasks of one CPU each, on the instance this process is connected to, else
    on a new local one with ``workers`` CPUs, or on the cluster at ``address`` ("auto" or
    HOST:PORT). ``progress``: one tqdm bar (runs done, episodes done, ETA). ``log`` gets
    one line per finished run (default: printed above the bar).
    """
    runner = _backend(backend, workers, address)
    outcomes: list[Outcome | None] = [None] * len(jobs)
    for i, job in enumerate(jobs):
        if _already_finished(job):
            outcomes[i] = _finished_outcome(job.config, Path(job.run_dir), "skipped", 0.0)
    pending = [(i, job) for i, job in enumerate(jobs) if outcomes[i] is None]
    # Start the backend first: a cluster that cannot be reached fails before the bar shows.
    events = runner(pending) if pending else (event for event in ())
    display = _Display(jobs, outcomes, progress, log)
    if len(pending) < len(jobs):
        display.line(f"{len(jobs) - len(pending)} of {len(jobs)} runs already finished: skipped")
    try:
        with contextlib.closing(events):
            for event in events:
                if event is not None:
                    outcomes[event[0]] = event[1]
                    display.finished(event[0])
                display.refresh()
    except KeyboardInterrupt:
        display.close()
        print("sweep interrupted: finished runs are kept and running ones checkpointed; "
              "run the same command again to continue", file=sys.stderr)
        raise
    display.close()
    return outcomes  # type: ignore[return-value]  (every job has its outcome now)


def _already_finished(job: Job) -> bool:
    try:
        return run_state(job.config, Path(job.run_dir)) == "finished"
    except UserError:
        return False  # run_one reports it as this job's failure


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def check_backend(name: str, workers: int | None, address: str | None) -> int:
    """Refuse bad backend settings (and a missing Ray) before anything runs; returns the
    number of workers (default: this machine's cores)."""
    if name not in BACKENDS:
        raise UserError(f"unknown backend {name!r}; choose one of {', '.join(BACKENDS)}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise UserError(f"workers must be a positive integer, got {workers!r}")
    if name == "local" and address is not None:
        raise UserError("--address needs --backend ray")
    if name == "ray":
        import_ray()
        if address is not None:
            check_reachable(address)
    return workers or default_workers()


def _backend(name: str, workers: int | None, address: str | None):
    """A function from the pending (index, job) pairs to an iterator that yields
    (index, outcome) as jobs finish and None on each idle poll."""
    workers = check_backend(name, workers, address)
    if name == "local":
        return lambda pending: _run_local(pending, workers)

    def ray_runner(pending):
        ray = import_ray()
        return _run_ray(ray, pending, started=connect_ray(ray, address, workers))

    return ray_runner


class _Display:
    """The sweep's one progress bar and its one line per finished run."""

    def __init__(self, jobs: list[Job], outcomes: list, enabled: bool, log):
        from tqdm import tqdm

        self.jobs, self.outcomes = jobs, outcomes
        self.log = log or (lambda text: tqdm.write(text, file=sys.stdout))
        self.bar = tqdm(total=sum(job.config.episodes for job in jobs), initial=self._done(),
                        unit="ep", desc="sweep", disable=not enabled, dynamic_ncols=True)
        self.refresh()

    def _done(self) -> int:
        """Episodes done: a job with an outcome counts in full (a failed one will do no
        more); a running or pending one by its progress file."""
        return sum(job.config.episodes if outcome is not None else _progress_of(job)
                   for job, outcome in zip(self.jobs, self.outcomes))

    def refresh(self) -> None:
        if self.bar.disable:
            return
        finished = [o for o in self.outcomes if o is not None]
        failed = sum(not o.ok for o in finished)
        self.bar.n = self._done()
        self.bar.set_postfix_str(f"runs {len(finished)}/{len(self.jobs)}"
                                 + (f", {failed} failed" if failed else ""), refresh=False)
        self.bar.refresh()

    def finished(self, i: int) -> None:
        self.line(_outcome_line(self.jobs[i], self.outcomes[i]))

    def line(self, text: str) -> None:
        self.log(text)

    def close(self) -> None:
        self.refresh()
        self.bar.close()


def _progress_of(job: Job) -> int:
    try:
        return min(int((Path(job.run_dir) / PROGRESS_FILE).read_text()), job.config.episodes)
    except (OSError, ValueError):
        return 0


def _outcome_line(job: Job, outcome: Outcome) -> str:
    name = job.label or str(job.run_dir)
    if outcome.status == "failed":
        return f"FAILED {name}: {outcome.reason}"
    if outcome.status == "interrupted":
        return f"interrupted {name} at episode {outcome.episodes}"
    return (f"{outcome.status} {name}: {outcome.episodes} episodes, last {WINDOW}: success "
            f"{outcome.success:.2f}, steps {outcome.steps:.0f}; {outcome.wall_seconds:.0f} s")


# ---------------------------------------------------------------------------- local backend

def _run_local(pending: list[tuple[int, Job]], workers: int) -> Iterator:
    """Jobs in a pool of spawned processes (spawn: no fork of a driver that holds threads)."""
    pool = ProcessPoolExecutor(max_workers=min(workers, len(pending)),
                               mp_context=multiprocessing.get_context("spawn"),
                               initializer=_handle_interrupts_in_worker)
    futures = {pool.submit(_run_in_worker, job.config, job.run_dir, job.hooks): (i, job)
               for i, job in pending}
    try:
        remaining = set(futures)
        while remaining:
            done, remaining = wait(remaining, timeout=POLL_SECONDS, return_when=FIRST_COMPLETED)
            if not done:
                yield None
            for future in done:
                i, job = futures[future]
                yield i, _local_result(future, job)
    finally:
        # On an interrupt the workers got SIGINT too: train() checkpoints and returns; let
        # them finish that, and start nothing new.
        pool.shutdown(wait=True, cancel_futures=True)


_running = False
"""In a local worker: whether it is inside a run (see `_handle_interrupts_in_worker`)."""


def _run_in_worker(config: RunConfig, run_dir: Path, hooks: tuple) -> Outcome:
    global _running
    _running = True
    try:
        return run_one(config, run_dir, hooks)
    finally:
        _running = False


def _handle_interrupts_in_worker() -> None:
    """Ctrl-C reaches every worker: a running one gets KeyboardInterrupt (train() then
    checkpoints), an idle one just exits (instead of printing a traceback)."""
    import signal

    def interrupt(signum, frame):
        if _running:
            raise KeyboardInterrupt
        raise SystemExit(130)

    signal.signal(signal.SIGINT, interrupt)


def _local_result(future, job: Job) -> Outcome:
    try:
        return future.result()
    except BaseException as exc:  # noqa: BLE001 (a worker that died, e.g. BrokenProcessPool)
        return Outcome(str(job.run_dir), "failed", reason=f"worker died: {one_line(exc)}")


# ---------------------------------------------------------------------------- Ray backend

def import_ray():
    try:
        import ray
    except ImportError:
        raise UserError("the ray backend needs Ray: pip install 'chaos-mj[ray]' "
                        "(or pip install ray)") from None
    return ray


def connect_ray(ray, address: str | None, workers: int) -> bool:
    """Use the Ray instance this process holds, else connect to ``address``, else start a
    local one with ``workers`` CPUs. True when this call connected (the caller shuts down)."""
    if ray.is_initialized():
        return False
    quiet = {"logging_level": logging.WARNING}
    if address is None:
        ray.init(num_cpus=workers, include_dashboard=False, **quiet)
        return True
    check_reachable(address)
    try:
        ray.init(address=address, **quiet)
    except (ConnectionError, RuntimeError) as exc:
        raise UserError(f"cannot connect to the Ray cluster at {address}: "
                        f"{one_line(exc)}") from None
    return True


def check_reachable(address: str, timeout: float = 5.0) -> None:
    """Fail fast on a HOST:PORT nobody listens on (ray.init would retry for minutes)."""
    if address == "auto":
        return  # Ray itself reports at once when no local cluster runs
    host, sep, port = address.split("://")[-1].rpartition(":")
    if not sep or not host or not port.isdigit():
        raise UserError(f"--address must be auto or HOST:PORT, got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        raise UserError(f"cannot reach the Ray cluster at {address} ({exc}); start it with "
                        "`ray start --head` on the head node, or check the address") from None


def _run_ray(ray, pending: list[tuple[int, Job]], started: bool) -> Iterator:
    """Jobs as Ray tasks of one CPU each; shuts Ray down at the end if it ``started`` it."""
    try:
        task = ray.remote(num_cpus=1)(run_one)
        refs = {task.remote(job.config, str(job.run_dir), job.hooks): (i, job)
                for i, job in pending}
        remaining = list(refs)
        try:
            while remaining:
                done, remaining = ray.wait(remaining, num_returns=1, timeout=POLL_SECONDS)
                if not done:
                    yield None
                for ref in done:
                    i, job = refs[ref]
                    yield i, _ray_result(ray, ref, job)
        except BaseException:
            _cancel_ray(ray, remaining)
            raise
    finally:
        if started:
            ray.shutdown()


def _ray_result(ray, ref, job: Job) -> Outcome:
    try:
        return ray.get(ref)
    except ray.exceptions.RayError as exc:  # the worker died or the task was lost
        return Outcome(str(job.run_dir), "failed", reason=f"ray task failed: {one_line(exc)}")


def _cancel_ray(ray, refs: list) -> None:
    """Ray delivers KeyboardInterrupt to a cancelled running task, so train() checkpoints
    it; wait a little for that, then leave."""
    for ref in refs:
        ray.cancel(ref)
    if refs:
        ray.wait(refs, num_returns=len(refs), timeout=30)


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


def episodes_to_success(rows: list[dict], target: float = SUCCESS_TARGET,
                        window: int = WINDOW) -> Milestone | None:
    """The first episode whose trailing-``window`` success rate is >= ``target`` (a full
    window: never before episode ``window``), with the env steps done by then; None if
    never. ``rows`` are metrics rows (``reached``, ``env_steps``) in episode order."""
    if len(rows) < window:
        return None
    # Integer counts, so 90 of 100 compares as exactly 0.9.
    hits = np.cumsum([bool(r["reached"]) for r in rows])
    in_window = hits[window - 1:] - np.concatenate(([0], hits[:-window]))
    reached = np.flatnonzero(in_window / window >= target)
    if not reached.size:
        return None
    row = rows[reached[0] + window - 1]
    return Milestone(int(row["episode"]), int(row["env_steps"]))


def final_stats(rows: list[dict], window: int = WINDOW) -> tuple[float | None, float | None]:
    """(success rate, mean steps) over the last ``window`` rows; (None, None) if none."""
    recent = rows[-window:]
    if not recent:
        return None, None
    return (float(np.mean([bool(r["reached"]) for r in recent])),
            float(np.mean([r["steps"] for r in recent])))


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


# ============================================================================ aggregation

@dataclasses.dataclass
class RunSummary:
    """The numbers of one run of a configuration (its first `episodes` rows)."""

    seed: int
    outcome: Outcome
    """What `run_sweep` reported for it."""
    success: float | None = None
    """Success rate over the last `WINDOW` episodes (None: failed)."""
    steps: float | None = None
    """Mean steps to goal over the last `WINDOW` episodes (None: failed)."""
    to_target: Milestone | None = None
    """When its trailing success first reached `SUCCESS_TARGET` (None: never, or failed)."""
    curve: np.ndarray | None = None
    """Trailing-`WINDOW` mean steps to goal per episode (None: failed)."""


@dataclasses.dataclass
class ConfigSummary:
    """One configuration over its seeds."""

    configuration: Configuration
    run_dir: str
    """Its seeds' parent directory, relative to OUT."""
    all_runs: list[RunSummary]
    """Every seed, in sweep order, finished or not."""

    @property
    def runs(self) -> list[RunSummary]:
        """The seeds that finished."""
        return [r for r in self.all_runs if r.outcome.ok]

    @property
    def failed(self) -> list[RunSummary]:
        return [r for r in self.all_runs if not r.outcome.ok]

    def success(self) -> Estimate | None:
        return bootstrap_ci([r.success for r in self.runs])

    def steps(self) -> Estimate | None:
        return bootstrap_ci([r.steps for r in self.runs])

    def episodes_to_target(self) -> Estimate | None:
        """Over the seeds that reached the target."""
        return bootstrap_ci([r.to_target.episode for r in self.runs if r.to_target])

    def env_steps_to_target(self) -> Estimate | None:
        return bootstrap_ci([r.to_target.env_steps for r in self.runs if r.to_target])

    def reached(self) -> int:
        return sum(r.to_target is not None for r in self.runs)

    def reached_fraction(self) -> float | None:
        """Fraction of the finished seeds that reached the target."""
        return self.reached() / len(self.runs) if self.runs else None

    def curves(self) -> np.ndarray:
        """(finished seeds x episodes)."""
        return np.array([r.curve for r in self.runs])


def summarise_run(seed: int, outcome: Outcome, episodes: int) -> RunSummary:
    if not outcome.ok:
        return RunSummary(seed, outcome)
    rows = read_metrics(Path(outcome.run_dir))[:episodes]
    return RunSummary(seed, outcome, *final_stats(rows), episodes_to_success(rows),
                      trailing_mean([r["steps"] for r in rows]))


def summarise(sweep: Sweep, outcomes: list[Outcome]) -> list[ConfigSummary]:
    """Per configuration, from the run directories (outcomes in `Sweep.jobs` order)."""
    outcome_of = iter(outcomes)
    return [ConfigSummary(c, f"runs/{c.dir_name(sweep.task)}",
                          [summarise_run(seed, next(outcome_of), c.episodes)
                           for seed in sweep.seeds])
            for c in sweep.configurations]


def aggregate(sweep: Sweep, out: str | os.PathLike, outcomes: list[Outcome]) -> list[ConfigSummary]:
    """Write summary.csv, summary.md, runs.csv and curves.png into ``out``."""
    out = Path(out)
    summaries = summarise(sweep, outcomes)
    write_summary_csv(summaries, out / "summary.csv")
    write_runs_csv(summaries, out / "runs.csv")
    plot_curves(summaries, out / "curves.png")
    write_summary_md(sweep, summaries, out / "summary.md")
    return summaries


def write_sweep_json(sweep: Sweep, out: str | os.PathLike) -> Path:
    path = Path(out) / "sweep.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(sweep.to_dict(), indent=2) + "\n")
    return path


# ---------------------------------------------------------------------------- tables

TARGET = f"{SUCCESS_TARGET:g}"
SUMMARY_COLUMNS = ("label", "agent", "preset", "agent_options", "task_options", "episodes",
                   "seeds", "failed", *(f"{m}_{s}" for m in ("success", "steps",
                   f"episodes_to_{TARGET}", f"env_steps_to_{TARGET}")
                   for s in ("mean", "ci_low", "ci_high")), f"reached_{TARGET}", "run_dir")


def _number(value) -> str:
    if value is None:
        return ""
    return str(value) if isinstance(value, int) else repr(round(float(value), 4))


def _estimate_cells(estimate: Estimate | None) -> list[str]:
    return [_number(v) for v in (estimate or (None, None, None))]


def write_summary_csv(summaries: list[ConfigSummary], path: Path) -> Path:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(SUMMARY_COLUMNS)
        for s in summaries:
            c = s.configuration
            writer.writerow([c.label, c.agent, c.preset,
                             json.dumps(c.agent_options, sort_keys=True),
                             json.dumps(c.task_options, sort_keys=True), c.episodes,
                             len(s.runs), len(s.failed),
                             *_estimate_cells(s.success()), *_estimate_cells(s.steps()),
                             *_estimate_cells(s.episodes_to_target()),
                             *_estimate_cells(s.env_steps_to_target()),
                             _number(s.reached_fraction()), s.run_dir])
    return path


def write_runs_csv(summaries: list[ConfigSummary], path: Path) -> Path:
    """One row per run: its own numbers, or why it failed."""
    with open(path, "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(["label", "seed", "status", "episodes", "success", "steps",
                         f"episodes_to_{TARGET}", f"env_steps_to_{TARGET}", "reason", "run_dir"])
        for s in summaries:
            for r in s.all_runs:
                o, milestone = r.outcome, r.to_target or (None, None)
                writer.writerow([s.configuration.label, r.seed, o.status, o.episodes,
                                 _number(r.success), _number(r.steps), _number(milestone[0]),
                                 _number(milestone[1]), o.reason, f"{s.run_dir}/seed{r.seed}"])
    return path


def _format_estimate(estimate: Estimate | None, digits: int, thousands: bool = False) -> str:
    if estimate is None:
        return "—"
    spec = f",.{digits}f" if thousands else f".{digits}f"
    mean, low, high = (format(v, spec) for v in estimate)
    return f"{mean} [{low}, {high}]"


def write_summary_md(sweep: Sweep, summaries: list[ConfigSummary], path: Path) -> Path:
    seeds = ", ".join(map(str, sweep.seeds))
    lines = [
        "# Sweep summary", "",
        f"{len(summaries)} configuration(s) x {len(sweep.seeds)} seed(s) ({seeds}) on "
        f"`{sweep.task}`; the grid is in `sweep.json`, every run's numbers in `runs.csv`.", "",
        f"Each cell: mean over seeds [95 % bootstrap CI, {BOOTSTRAP_RESAMPLES:,} resamples of "
        f"the seeds]. Success and steps: the last {WINDOW} episodes of each run (a failed "
        f"episode counts its full time limit). Episodes / env steps to {TARGET}: the first "
        f"episode whose trailing-{WINDOW}-episode success rate is >= {TARGET}, over the seeds "
        "that reach it.", "",
        f"| configuration | seeds | episodes | success (last {WINDOW}) | steps to goal "
        f"(last {WINDOW}) | episodes to {TARGET} | env steps to {TARGET} | seeds reaching "
        f"{TARGET} |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        fraction = s.reached_fraction()
        seeds_cell = f"{len(s.runs)}" + (f" ({len(s.failed)} failed)" if s.failed else "")
        reached = "—" if fraction is None else f"{fraction:.2f} ({s.reached()}/{len(s.runs)})"
        lines.append(f"| {_md_cell(s.configuration.label)} | {seeds_cell} | "
                     f"{s.configuration.episodes} | {_format_estimate(s.success(), 2)} | "
                     f"{_format_estimate(s.steps(), 1)} | "
                     f"{_format_estimate(s.episodes_to_target(), 0)} | "
                     f"{_format_estimate(s.env_steps_to_target(), 0, thousands=True)} | "
                     f"{reached} |")
    lines += ["", "![mean steps to goal per configuration](curves.png)", ""]
    failures = [(s, r) for s in summaries for r in s.failed]
    if failures:
        lines += ["## Failed runs", ""]
        lines += [f"- {_md_cell(s.configuration.label)}, seed {r.seed} (`{s.run_dir}/seed{r.seed}`,"
                  f" {r.outcome.status}): {_md_cell(r.outcome.reason)}" for s, r in failures]
        lines.append("")
    path.write_text("\n".join(lines))
    return path


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


# ---------------------------------------------------------------------------- figure

def plot_curves(summaries: list[ConfigSummary], path: Path, points: int = 400) -> Path:
    """Mean (over seeds) trailing-100 steps to goal per configuration, with its 95 %
    bootstrap band, one colour each. At most ``points`` episodes are drawn per curve, which
    keeps the bootstrap cheap for long runs and changes nothing visible."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = plt.get_cmap("tab10" if len(summaries) <= 10 else "tab20")
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=110)
    for i, s in enumerate(summaries):
        if not s.runs:
            continue  # every seed failed: nothing to draw (the summary says why)
        curves = s.curves()
        episodes = curves.shape[1]
        at = np.unique(np.linspace(0, episodes - 1, min(points, episodes)).round().astype(int))
        mean, low, high = bootstrap_band(curves[:, at])
        colour = colours(i % colours.N)
        ax.plot(at + 1, mean, color=colour, lw=1.6,
                label=f"{s.configuration.label} ({len(s.runs)} seeds)")
        ax.fill_between(at + 1, low, high, color=colour, alpha=0.2, lw=0)
    ax.set_xlabel("episode")
    ax.set_ylabel(f"steps to goal (mean of last {WINDOW} episodes)")
    ax.set_title("steps to goal per configuration: mean over seeds, 95 % bootstrap CI")
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
