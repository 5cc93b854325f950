"""The terrain scene's plateau, physically: a robot driven head-on up each 15 degree slope
reaches the goal on it, sees the goal column all the way, and a goal-seeking driver gets onto
it from a corner too (the diagnoses of why the terrain was not learned)."""

import math

import numpy as np
import pytest

from chaos_mj import tasks
from chaos_mj.tasks.base import Layout
from conftest import load_study

# The plateau (0.3 m high, x -3..3, y 5.5..10 against the north wall) and three of its slopes:
# a start 2-3 m before each slope's foot, facing the goal at (0, 8) head-on.
RAMP_STARTS = {"front": (0.0, 2.0, 90.0), "east": (7.0, 7.75, 180.0), "west": (-7.0, 7.75, 0.0)}
PLATEAU_ROOT_HEIGHT = 0.3 + 0.1  # the plateau plus the robots' wheel radius


def climb(robot: str, side: str, steps: int = 40):
    """Drive full ahead from the side's start; the env and (heading, root height, goal seen)
    after every step."""
    env = tasks.load("reach_avoid", seed=0, robot=robot, scene="terrain")
    x, y, heading = RAMP_STARTS[side]
    env.task.fixed_layout = Layout((x, y), math.radians(heading), (8.0, -8.0))
    env.reset()
    rows = []
    for _ in range(steps):
        ts = env.step(np.array([0.5, 0.5]))
        rows.append((env.physics.robot_heading(), env.physics.robot_attitude()[0],
                     ts.observation["goal"].max() > 0))
        if ts.last():
            break
    return env, rows


@pytest.mark.parametrize("robot", ["two_wheeled_rover", "four_wheeled"])
@pytest.mark.parametrize("side", RAMP_STARTS)
def test_head_on_up_each_ramp_onto_the_plateau_and_the_goal(robot, side):
    env, rows = climb(robot, side)
    reached = env.task.step_facts()[0]
    headings = np.unwrap([math.radians(RAMP_STARTS[side][2])] + [h for h, _, _ in rows])
    assert reached, f"{robot} from the {side} did not reach the goal in {len(rows)} steps"
    assert np.max(np.abs(headings - headings[0])) < 0.05  # straight up, not at an angle
    assert rows[-1][1] == pytest.approx(PLATEAU_ROOT_HEIGHT, abs=0.02)  # on the plateau


@pytest.mark.parametrize("robot", ["two_wheeled_rover", "four_wheeled"])
@pytest.mark.parametrize("side", RAMP_STARTS)
def test_the_goal_column_is_seen_on_every_step_of_a_climb(robot, side):
    _, rows = climb(robot, side)
    assert all(seen for _, _, seen in rows), [i for i, (_, _, seen) in enumerate(rows) if not seen]


def test_the_paper_robots_rigid_casters_turn_it_away_at_the_ramps_foot():
    """The diagnosis that the rover answers: the rear caster, still on the floor, holds the
    wheels above the ramp, and two_wheeled ends on the plateau 0.7 rad off its heading,
    past the goal (the paper's arena keeps this robot as it is)."""
    env, rows = climb("two_wheeled", "front", steps=60)
    assert not env.task.step_facts()[0]
    assert abs(rows[-1][0] - math.pi / 2) > 0.3


@pytest.mark.parametrize("robot", ["two_wheeled_rover", "four_wheeled"])
@pytest.mark.parametrize("x", [6.5, -6.5])
def test_a_goal_seeking_driver_climbs_onto_the_plateau_at_a_corner(robot, x):
    """From the south-east and south-west the straight line to the goal crosses the plateau's
    corner. Ramps on three sides left a 0.3 m step there, where a policy that heads for the
    goal stuck (4 of 30 layouts of the scripted driver); the mound's slopes meet at the
    corners."""
    env = tasks.load("reach_avoid", seed=0, robot=robot, scene="terrain")
    env.task.fixed_layout = Layout((x, 2.0), math.atan2(6.0, -x), (8.0, -8.0))
    reached, steps, _, _ = load_study("terrain_reach").drive(env)
    assert reached, f"{robot} from ({x}, 2) stopped short of the goal"
    assert steps < 100
