"""Where does a learned policy fail? Its frozen episodes that miss the goal, one line each.

    python scripts/studies/frozen_failures.py RUN [--layouts 100]

Rolls the run's latest checkpoint out frozen (learn=False) on the same fresh layouts as
`chaos-mj evaluate` (`chaos_mj.analysis.frozen.frozen_episodes`, which its score uses), so its count of failures
is 1 - the frozen success that evaluate reports for the run. For each failed episode it
prints where the robot started and ended, the terrain's height under it at the end (0: the
floor) and whether it ended against the obstacle: a policy stuck on the terrain, at the
obstacle, or wandering the flat, e.g. along a wall.
"""

from __future__ import annotations

import argparse

from chaos_mj.analysis.frozen import frozen_episodes
from chaos_mj.training import load_agent


def failures(run, layouts: int = 100) -> list[dict]:
    """The frozen episodes of `run` (a run directory or a checkpoint) that missed the goal."""
    missed = []
    for episode, (stats, env) in enumerate(frozen_episodes(load_agent(run), layouts)):
        if stats.success:
            continue
        physics, start = env.physics, env.task.last_layout
        x, y = physics.robot_xy()
        missed.append({"episode": episode, "steps": stats.steps,
                       "start": tuple(float(v) for v in start.robot_xy), "end": (float(x), float(y)),
                       "ground": float(physics.surface_height(x, y)),
                       "at_obstacle": bool(physics.obstacle_contact())})
    return missed


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run", help="run directory or checkpoint")
    parser.add_argument("--layouts", type=int, default=100)
    args = parser.parse_args(argv)
    missed = failures(args.run, args.layouts)
    print(f"{args.run}: {len(missed)} of {args.layouts} frozen episodes missed the goal")
    for row in missed:
        where = "against the obstacle" if row["at_obstacle"] else "clear of the obstacle"
        print(f"  episode {row['episode']}: {row['steps']} steps, from ({row['start'][0]:.1f}, "
              f"{row['start'][1]:.1f}) to ({row['end'][0]:.2f}, {row['end'][1]:.2f}), ground "
              f"{row['ground']:.2f} m, {where}")


if __name__ == "__main__":
    main()
