"""Do an observation's lit cells quench the untrained network's own wandering?

    python scripts/studies/input_quench.py [--task rooms] [--seeds 0 1 2 3 4] [--dark walls]
        [--steps 300] [--settle 50] [--task-option NAME=VALUE]

For each seed, the run's learner as built (its initial weights; learn=False) is driven by one
observation held fixed: the first of the seed's first episode. With the input constant, all
that moves the actor's output is its own recurrent dynamics, so the mean |o_t - o_{t-1}| over
the `--steps` steps after `--settle` is the exploration the network brings by itself (the
metrics' output-change column), and the share of hidden units with |x| > 0.45 its saturation.
Each part named by `--dark` (a key of the task's observation: rooms' goal, button, walls) is
then zeroed, the rest kept, and the same measured again.

The rooms' wall ring lights nearly every one of its 72 cells (every wall is within 8.5 m of a
room's every point, so each reads at least 0.57), where reach_avoid's rings light a few
(docs/rooms.md, "Where it fails").
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from chaos_mj.errors import UserError
from chaos_mj.training import RunConfig, make_agent, make_env
from chaos_mj.training.config import parse_assignments
from chaos_mj.training.episode import SATURATION_LEVEL  # the metrics' hidden_saturation level


def held_input_wandering(config: RunConfig, dark: tuple[str, ...] = (), steps: int = 300,
                         settle: int = 50) -> dict:
    """{"output_change", "saturation", "input_sum", "lit_cells"} of the untrained learner of
    `config` driven by its first observation held fixed, with the parts in `dark` zeroed."""
    env = make_env(config)
    observation = dict(env.reset().observation)
    unknown = sorted(set(dark) - set(observation))
    if unknown:
        raise UserError(f"--dark {', '.join(unknown)}: no part of the task's observation "
                        f"(its parts: {', '.join(observation)})")
    for name in dark:
        observation[name] = np.zeros_like(observation[name])
    held = env.task.flat_observation(observation)
    agent = make_agent(config, env)
    agent.begin_episode(held)
    changes, saturation = [], []
    for step in range(settle + steps):
        agent.observe(0.0, held, 1.0, False, learn=False)
        if step >= settle:
            changes.append(agent.last_output_change)
            saturation.append(np.mean(np.abs(agent.hidden_outputs) > SATURATION_LEVEL))
    return {"output_change": float(np.mean(changes)), "saturation": float(np.mean(saturation)),
            "input_sum": float(held.sum()), "lit_cells": int(np.count_nonzero(held))}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="rooms")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--dark", nargs="+", default=["walls"],
                        help="observation parts zeroed in the second measurement")
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--settle", type=int, default=50)
    parser.add_argument("--task-option", action="append", default=[], metavar="NAME=VALUE")
    args = parser.parse_args(argv)
    try:
        options = parse_assignments(args.task_option, "--task-option")
        print(f"| seed | as seen: output change | saturation | input sum (lit cells) | "
              f"{', '.join(args.dark)} dark: output change | saturation | input sum |")
        print("|---|---|---|---|---|---|---|")
        for seed in args.seeds:
            config = RunConfig(task=args.task, seed=seed, task_options=options).validate()
            seen = held_input_wandering(config, (), args.steps, args.settle)
            dark = held_input_wandering(config, tuple(args.dark), args.steps, args.settle)
            print(f"| {seed} | {seen['output_change']:.3f} | {seen['saturation']:.2f} | "
                  f"{seen['input_sum']:.1f} ({seen['lit_cells']}) | {dark['output_change']:.3f} | "
                  f"{dark['saturation']:.2f} | {dark['input_sum']:.1f} |")
    except UserError as exc:
        print(f"input_quench: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
