"""Tasks of one's own, defined outside chaos_mj: reach_avoid with the goal sensor only (72
inputs instead of 144), and reach_avoid with its episode facts renamed.

Used as ``--task tests/toy_goal_only.py:goal_only`` (a file) or ``toy_goal_only:goal_only`` (a
module on the path), and ``...:arrive``; nothing in chaos_mj names them.
"""

import collections

from chaos_mj.tasks import reach_avoid
from chaos_mj.tasks.base import Fact


class GoalOnly(reach_avoid.ReachAvoid):
    """The reach-avoid arena and rules; the robot sees the goal only."""

    def observation_spec(self, physics):
        return collections.OrderedDict(goal=super().observation_spec(physics)["goal"])

    def get_observation(self, physics):
        return collections.OrderedDict(goal=super().get_observation(physics)["goal"])


def goal_only(random=None, environment_kwargs=None, **options):
    return reach_avoid.environment(GoalOnly, random, environment_kwargs, **options)


class Arrive(reach_avoid.ReachAvoid):
    """The reach-avoid arena with episode facts of its own: "arrived", the success, holds
    once the robot has driven ARRIVE_STEPS steps (and ends the episode), and "bumps" counts
    the steps touching the obstacle. Nothing outside the task may assume that success is
    called "reached", or what it means."""

    EPISODE_FACTS = (Fact("arrived", counted=False, label="arrived", success=True),
                     Fact("bumps", counted=True, label="bumped"))
    ARRIVE_STEPS = 3
    _steps = 0

    def initialize_episode(self, physics):
        self._steps = 0
        super().initialize_episode(physics)  # which may step the physics to settle it
        self._steps = 0

    def after_step(self, physics):
        super().after_step(physics)
        self._steps += 1
        self._reached = self._steps >= self.ARRIVE_STEPS  # the rewarded, terminal fact


def arrive(random=None, environment_kwargs=None, **options):
    return reach_avoid.environment(Arrive, random, environment_kwargs, **options)
