"""Where does a learned policy fail? Its frozen episodes that miss the goal, one line each.

    python scripts/studies/frozen_failures.py RUN [--layouts 100] [--driver]

Rolls the run's latest checkpoint out frozen (learn=False) on the same fresh layouts as
`chaos-mj evaluate` (`chaos_mj.analysis.frozen.frozen_episodes`, which its score uses), so its count of failures
is 1 - the frozen success that evaluate reports for the run. For each failed episode it
prints where the robot started and ended, the terrain's height under it at the end (0: the
floor) and whether it ended against the obstacle: a policy stuck on the terrain, at the
obstacle, or wandering the flat, e.g. along a wall. ``--driver`` also drives each missed
layout with the scripted goal-seeking driver of terrain_reach.py (no learning; straight for
the goal): a miss that the driver also fails is a layout whose straight way is blocked.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from chaos_mj.analysis.frozen import frozen_episodes
from chaos_mj.training import load_agent, make_env

sys.path.insert(0, str(Path(__file__).resolve().parent))  # its sibling study, by path
from terrain_reach import drive  # noqa: E402  (scripts/studies/terrain_reach.py)


def failures(run, layouts: int = 100, driver: bool = False) -> list[dict]:
    """The frozen episodes of `run` (a run directory or a checkpoint) that missed the goal;
    with `driver`, each also says whether the scripted driver reaches the goal from the
    same layout."""
    missed = []
    loaded = load_agent(run)
    driver_env = make_env(loaded.run_config) if driver else None
    for episode, (stats, env) in enumerate(frozen_episodes(loaded, layouts)):
        if stats.success:
            continue
        physics, start = env.physics, env.task.last_layout
        x, y = physics.robot_xy()
        missed.append({"episode": episode, "steps": stats.steps,
                       "start": tuple(float(v) for v in start.robot_xy), "end": (float(x), float(y)),
                       "ground": float(physics.surface_height(x, y)),
                       "at_obstacle": bool(physics.obstacle_contact())})
        if driver:
            driver_env.task.fixed_layout = start
            missed[-1]["driver_reached"] = drive(driver_env)[0]
    return missed


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run", help="run directory or checkpoint")
    parser.add_argument("--layouts", type=int, default=100)
    parser.add_argument("--driver", action="store_true",
                        help="drive each missed layout with the scripted goal-seeking driver")
    args = parser.parse_args(argv)
    missed = failures(args.run, args.layouts, args.driver)
    print(f"{args.run}: {len(missed)} of {args.layouts} frozen episodes missed the goal")
    if args.driver:
        print(f"  the scripted driver reaches the goal on "
              f"{sum(row['driver_reached'] for row in missed)} of these {len(missed)} layouts")
    for row in missed:
        where = "against the obstacle" if row["at_obstacle"] else "clear of the obstacle"
        print(f"  episode {row['episode']}: {row['steps']} steps, from ({row['start'][0]:.1f}, "
              f"{row['start'][1]:.1f}) to ({row['end'][0]:.2f}, {row['end'][1]:.2f}), ground "
              f"{row['ground']:.2f} m, {where}"
              + ("" if "driver_reached" not in row else
                 "; the driver " + ("reaches" if row["driver_reached"] else "misses") + " it"))


if __name__ == "__main__":
    main()
