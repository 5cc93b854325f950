"""``chaos-mj compare``: the chaos-based learners, the noise baseline, PPO and RecurrentPPO
side by side on a task (default reach_avoid), on the same seeds and env-step budget
(`chaos_mj.experiments.compare`)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from chaos_mj import learners
from chaos_mj.cli import _variant_flags
from chaos_mj.errors import UserError
from chaos_mj.experiments.baselines import BASELINES

NAME = "compare"
HELP = ("the learners, PPO and RecurrentPPO on the same seeds and env steps: "
        "tables (compare.md, compare.csv) and learning curves (compare.png)")

LEARNERS = tuple(learners.LEARNERS)
"""The registered learners: each gets --NAME-preset and --NAME-set (td3_cbrl: --td3-cbrl-...)."""
AGENTS = (*LEARNERS, *BASELINES)
DEFAULTS = {"task": "reach_avoid", "seeds": "3", "env_steps": 300_000,
            "agents": "chaotic,noise,ppo",
            "out": Path("runs/compare"), "workers": min(2, os.cpu_count() or 1),
            **{f"{agent}_preset": "default" for agent in LEARNERS}}


def _flag(agent: str) -> str:
    return agent.replace("_", "-")


def add_arguments(parser):
    parser.add_argument("--task", default=DEFAULTS["task"],
                        help="task name, or MODULE:FUNCTION / FILE.py:FUNCTION (default "
                        "reach_avoid)")
    parser.add_argument("--seeds", default=DEFAULTS["seeds"], metavar="N|LIST",
                        help="number of seeds (0..N-1) or a comma list (default 3)")
    parser.add_argument("--env-steps", default=DEFAULTS["env_steps"], metavar="STEPS",
                        help="environment steps per run (default 300000)")
    parser.add_argument("--agents", default=DEFAULTS["agents"],
                        help=f"comma list of {', '.join(AGENTS)} (default chaotic,noise,ppo)")
    parser.add_argument("--out", type=Path, default=DEFAULTS["out"],
                        help="output folder (default runs/compare)")
    parser.add_argument("--workers", default=DEFAULTS["workers"], metavar="N",
                        help="parallel processes (default 2)")
    for agent in LEARNERS:
        parser.add_argument(f"--{_flag(agent)}-preset", dest=f"{agent}_preset",
                            default=DEFAULTS[f"{agent}_preset"],
                            help=f"preset of the {agent} learner (default: default)")
        parser.add_argument(f"--{_flag(agent)}-set", dest=f"{agent}_set", action="append", default=[],
                            metavar="FIELD=VALUE",
                            help=f"a field of the {agent} learner's preset (repeatable)")
    parser.add_argument("--task-option", dest="task_options", action="append", default=[],
                        metavar="NAME=VALUE", help="a task option for every learner (repeatable)")
    _variant_flags.add(parser)


def parse_seeds(text: str) -> list[int]:
    """"3" -> [0, 1, 2]; "0,4,7" -> [0, 4, 7]."""
    try:
        if "," in text:
            seeds = [int(part) for part in text.split(",") if part.strip()]
        else:
            seeds = list(range(int(text)))
    except ValueError:
        raise UserError(f"--seeds must be a count or a comma list, got {text!r}") from None
    if not seeds or any(seed < 0 for seed in seeds):
        raise UserError("--seeds needs at least one seed, all >= 0")
    return seeds


def parse_agents(text: str) -> list[str]:
    agents = [part.strip() for part in text.split(",") if part.strip()]
    if not agents or set(agents) - set(AGENTS):
        raise UserError(f"--agents must be a comma list of {', '.join(AGENTS)}, got {text!r}")
    return agents


def positive_int(text, flag: str) -> int:
    value = int(text) if str(text).strip().isdigit() else 0
    if value < 1:
        raise UserError(f"{flag} must be a positive integer, got {text!r}")
    return value


def command_line(args) -> str:
    """The command that repeats this comparison: `chaos-mj compare` and the flags given
    other than their defaults, as the report names it."""
    parts = ["chaos-mj compare"]
    for name, default in DEFAULTS.items():
        if str(getattr(args, name)) != str(default):
            parts.append(f"--{name.replace('_', '-')} {getattr(args, name)}")
    for name, flag in (*((f"{agent}_set", f"--{_flag(agent)}-set") for agent in LEARNERS),
                       ("task_options", "--task-option")):
        parts += [f"{flag} {item}" for item in getattr(args, name)]
    parts += [f"--{name} {value}" for name, value in _variant_flags.options(args).items()]
    return " ".join(parts)


def run(args) -> int:
    from chaos_mj.experiments import compare
    from chaos_mj.paths import check_writable
    from chaos_mj.training.config import parse_assignments

    check_writable(args.out, "--out", folder=True)
    task_options = {**parse_assignments(args.task_options, "--task-option"),
                    **_variant_flags.options(args)}
    jobs = compare.make_jobs(
        parse_agents(args.agents), parse_seeds(args.seeds),
        positive_int(args.env_steps, "--env-steps"), args.out,
        presets={agent: getattr(args, f"{agent}_preset") for agent in LEARNERS},
        agent_options={agent: parse_assignments(getattr(args, f"{agent}_set"),
                                                f"--{_flag(agent)}-set") for agent in LEARNERS},
        task_options=task_options, task=args.task)
    workers = positive_int(args.workers, "--workers")
    try:
        text = compare.run_comparison(jobs, args.out, workers, command_line(args))
    except compare.RunsFailed as exc:  # not bad input: the runs' own failures, as a sweep's
        print(f"chaos-mj: error: {exc}", file=sys.stderr)
        return 1
    print(text)
    print(f"wrote {args.out / 'compare.md'}, compare.csv, compare.png")
    return 0
