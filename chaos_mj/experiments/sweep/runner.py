"""Running a sweep's jobs: `run_one` (the code every backend runs) and `run_sweep` (the
driver: skips finished runs, resumes interrupted ones, one progress bar, local processes or Ray)."""

from __future__ import annotations

import contextlib
import dataclasses
import multiprocessing
import os
import sys
import shutil
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any, Callable, Iterator

from chaos_mj.errors import UserError
from chaos_mj.experiments.sweep.stats import WINDOW, final_stats
from chaos_mj.training import RunConfig, read_metrics, read_run_config, train

PROGRESS_FILE = "progress"
"""Episodes done so far, written into the run directory by `run_one` (never metrics.csv)."""
PROGRESS_EVERY = 10
POLL_SECONDS = 0.5
"""How often the driver refreshes the progress bar while runs are in flight."""
BACKENDS = ("local", "ray")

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
        if state == "partial":  # train's resume drops rows past the checkpoint, torn ones too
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
    # Killed between config.json and its first checkpoint (only directories written before
    # runs were created whole can look like this): nothing to keep.
    shutil.rmtree(run_dir)
    return "new"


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
        from chaos_mj.experiments.sweep.ray_backend import check_reachable, import_ray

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
        from chaos_mj.experiments.sweep.ray_backend import (
            _run_ray,
            connect_ray,
            import_ray,
        )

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
