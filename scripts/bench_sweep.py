"""Does `chaos-mj sweep` scale? Time one sweep on 1 and 2 workers, on both backends, in one run.

    python scripts/bench_sweep.py [--seeds 8] [--episodes 300] [--work DIR]
    python scripts/bench_sweep.py --seeds 4 --episodes 50          # a quick try

Each phase runs the real command (`python -m chaos_mj.cli sweep ...`, so process start,
imports, Ray start-up and aggregation are all counted) into a fresh output folder:
local x 1 worker, local x 2, ray x 1, ray x 2 (a new local Ray instance with that many
CPUs), then the local x 2 sweep once more, finished. Targets (issue 14), as ratios measured
in this one run because the machine is shared and noisy:

    speed-up 2 vs 1 worker    >= 1.8x   on each backend
    Ray overhead over local   <= 10 %   (2 workers each)
    re-running a finished sweep < 10 s

It also checks that the four sweeps wrote byte-identical metrics.csv files. Per phase it
prints what separates the runner from the machine: the mean time of one run (from the runs'
timing.json; it grows when the cores are shared with other work), how busy the workers were
(run time / (workers x wall): the runner's own overhead and idle tails), the least wall time
those runs allow when each worker takes the next seed as it comes free (runs of unequal
length leave an idle tail that no runner taking seeds in order avoids), and how busy the
machine's cores were (everyone's work: a 1-worker phase on a quiet 2-core machine reads
about 50 %).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_SPEEDUP = 1.8
TARGET_RAY_OVERHEAD = 0.10
TARGET_RERUN_SECONDS = 10.0


def sweep_command(args, out: Path, backend: str, workers: int) -> list[str]:
    command = [sys.executable, "-m", "chaos_mj.cli", "sweep", "--out", str(out), "--quiet",
               "--seeds", *map(str, range(args.seeds)), "--episodes", str(args.episodes),
               "--backend", backend, "--workers", str(workers)]
    for option in args.task_options:
        command += ["--task-option", option]
    return command


def cpu_ticks() -> tuple[int, int]:
    """(busy, total) CPU ticks of the whole machine so far (Linux; zeros elsewhere)."""
    try:
        values = [int(v) for v in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
    except OSError:
        return 0, 0
    idle = values[3] + values[4]  # idle + iowait
    return sum(values) - idle, sum(values)


def timed(command: list[str]) -> tuple[float, float | None]:
    """Wall seconds of one command and how busy the machine's cores were meanwhile (0..1,
    everyone's work: other jobs on a shared machine show up here); output kept on failure."""
    busy0, total0 = cpu_ticks()
    start = time.perf_counter()
    result = subprocess.run(command, capture_output=True, text=True)
    wall = time.perf_counter() - start
    busy1, total1 = cpu_ticks()
    if result.returncode != 0:
        sys.exit(f"{' '.join(command)} failed ({result.returncode}):\n{result.stderr[-3000:]}")
    return wall, ((busy1 - busy0) / (total1 - total0) if total1 > total0 else None)


def run_seconds(out: Path) -> list[float]:
    """Each run's own training time (its timing.json), in seed order, to tell a slow runner
    from slow runs."""
    paths = sorted(out.glob("runs/*/seed*/timing.json"),
                   key=lambda p: int(p.parent.name.removeprefix("seed")))
    return [json.loads(p.read_text())["sessions"][-1]["wall_seconds"] for p in paths]


def in_order_bound(runs: list[float], workers: int) -> float:
    """Wall seconds of `runs` (in seed order) when each of `workers` takes the next run as it
    comes free and nothing else costs time: what a runner taking seeds in order can reach."""
    free = [0.0] * workers
    for seconds in runs:
        free[free.index(min(free))] += seconds
    return max(free)


def metrics_of(out: Path) -> dict[str, bytes]:
    paths = sorted(out.glob("runs/*/seed*/metrics.csv"))
    return {str(p.relative_to(out)): p.read_bytes() for p in paths}


def _percent(fraction: float | None) -> str:
    return "?" if fraction is None else f"{fraction * 100:.0f} %"


def verdict(ok: bool) -> str:
    return "meets target" if ok else "MISSES target"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8, help="seeds 0..N-1 (8)")
    parser.add_argument("--episodes", type=int, default=300, help="episodes per run (300)")
    parser.add_argument("--task-option", dest="task_options", action="append", default=[],
                        metavar="NAME=VALUE", help="task option of every run (repeatable), "
                        "e.g. time_limit_steps=200 for a quicker try")
    parser.add_argument("--repeats", type=int, default=1,
                        help="time every phase this many times and keep the best (1)")
    parser.add_argument("--work", type=Path, help="where the sweeps go (default: a temporary "
                        "folder, removed at the end)")
    args = parser.parse_args()

    work = args.work or Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    work.mkdir(parents=True, exist_ok=True)
    print(f"{args.seeds} seeds x {args.episodes} episodes; {os.cpu_count()} cores, load "
          f"average {os.getloadavg()[0]:.1f} at the start; sweeps in {work}")
    phases = [("local", 1), ("local", 2), ("ray", 1), ("ray", 2)]
    walls, outs, bounds = {}, {}, {}
    for repeat in range(args.repeats):
        # Alternate the order, so slow spells of a shared machine fall on different phases.
        for backend, workers in phases if repeat % 2 == 0 else phases[::-1]:
            out = outs[backend, workers] = work / f"{backend}_{workers}"
            shutil.rmtree(out, ignore_errors=True)
            wall, busy = timed(sweep_command(args, out, backend, workers))
            walls[backend, workers] = min(wall, walls.get((backend, workers), wall))
            runs = run_seconds(out)
            bound = in_order_bound(runs, workers)
            if wall <= walls[backend, workers]:  # the bound of the phase whose time is kept
                bounds[backend, workers] = bound
            print(f"  {backend:5s} x {workers} worker(s): {wall:7.1f} s; runs "
                  f"{sum(runs) / len(runs):5.1f} s each ({min(runs):.1f}-{max(runs):.1f}), "
                  f"in seed order at least {bound:.1f} s; workers busy "
                  f"{_percent(sum(runs) / (workers * wall))}; machine busy {_percent(busy)} "
                  f"of {os.cpu_count()} cores", flush=True)
    rerun, _ = timed(sweep_command(args, outs["local", 2], "local", 2))
    print(f"  re-run of the finished local x 2 sweep: {rerun:.1f} s")
    if args.repeats > 1:
        print(f"  (the ratios below use the best of {args.repeats} times per phase)")

    print("results:")
    for backend in ("local", "ray"):
        speedup = walls[backend, 1] / walls[backend, 2]
        allowed = bounds[backend, 1] / bounds[backend, 2]
        print(f"  {backend} speed-up, 2 vs 1 worker: {speedup:.2f}x (target >= "
              f"{TARGET_SPEEDUP}x): {verdict(speedup >= TARGET_SPEEDUP)}; these runs in seed "
              f"order allow {allowed:.2f}x")
    overhead = walls["ray", 2] / walls["local", 2] - 1
    print(f"  Ray overhead over local, 2 workers: {overhead * 100:+.1f} % (target <= "
          f"{TARGET_RAY_OVERHEAD * 100:.0f} %): {verdict(overhead <= TARGET_RAY_OVERHEAD)}")
    print(f"  re-run of a finished sweep: {rerun:.1f} s (target < {TARGET_RERUN_SECONDS:.0f} s): "
          f"{verdict(rerun < TARGET_RERUN_SECONDS)}")
    reference = metrics_of(outs["local", 1])
    same = all(metrics_of(out) == reference for out in outs.values())
    print(f"  metrics.csv byte-identical across the {len(outs)} sweeps ({len(reference)} runs "
          f"each): {'yes' if same else 'NO'}")
    if args.work is None:
        shutil.rmtree(work)


if __name__ == "__main__":
    main()
