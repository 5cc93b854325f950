"""Is training physics-bound? Time the learner's step against the task's env.step, in one run.

    python scripts/bench_training.py [--steps 20000] [--preset default] [--run-dir RUN_DIR]

On the real task with the real learner acting (episodes restart as they end), each control
step is timed in two parts: env.step, and the learner's whole step (observation vector,
TD, actor and critic updates, acting: `agent.observe`). Target (issue 3): learner <= 0.3x
env.step. With --run-dir, also prints that run's measured wall time and steps (timing.json).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


from chaos_mj.training.episode import Episode
from chaos_mj.training import RunConfig, make_agent, make_env


def measure(env, agent, n_steps: int) -> tuple[float, float, int]:
    """Seconds per step of env.step and of the learner's step, over n_steps of episodes."""
    env_time = learner_time = 0.0
    episodes = 0
    episode = Episode(env, agent, learn=True)
    episode.start()
    for _ in range(n_steps):
        start = time.perf_counter()
        ts = episode.env_step()
        middle = time.perf_counter()
        episode.learner_step(ts)  # the task's flat observation + agent.observe
        end = time.perf_counter()
        env_time += middle - start
        learner_time += end - middle
        if episode.done:
            episodes += 1
            episode.start()
    return env_time / n_steps, learner_time / n_steps, episodes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--preset", default="default")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--run-dir", type=Path)
    args = parser.parse_args()

    config = RunConfig(preset=args.preset)
    env = make_env(config)
    agent = make_agent(config, env)
    measure(env, agent, 500)  # warm-up: numba compilation, caches
    runs = [measure(env, agent, args.steps) for _ in range(args.repeats)]
    env_us = min(r[0] for r in runs) * 1e6
    learner_us = min(r[1] for r in runs) * 1e6
    print(f"env.step        {env_us:7.1f} us")
    print(f"learner step    {learner_us:7.1f} us  (flat observation, agent.observe, the episode loop's statistics)")
    print(f"ratio           {learner_us / env_us:7.2f}x  (target <= 0.3x)")
    per_step = (env_us + learner_us) * 1e-6
    print(f"steps/s         {1 / per_step:7.0f}  (env + learner, one core)")
    if args.run_dir:
        timing = json.loads((args.run_dir / "timing.json").read_text())["sessions"]
        wall = sum(s["wall_seconds"] for s in timing)
        steps = timing[-1]["env_steps_total"]
        print(f"{args.run_dir}: {timing[-1]['episodes_total']} episodes, {steps} env steps, "
              f"{wall / 60:.1f} min wall ({steps / wall:.0f} steps/s)")


if __name__ == "__main__":
    main()
