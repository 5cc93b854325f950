"""A task of one's own, defined outside chaos_mj: reach_avoid with the goal sensor only.

72 inputs instead of 144. Used as ``--task tests/toy_goal_only.py:goal_only`` (a file) or
``toy_goal_only:goal_only`` (a module on the path); nothing in chaos_mj names it.
"""

import collections

from chaos_mj.tasks import reach_avoid


class GoalOnly(reach_avoid.ReachAvoid):
    """The reach-avoid arena and rules; the robot sees the goal only."""

    def observation_spec(self, physics):
        return collections.OrderedDict(goal=super().observation_spec(physics)["goal"])

    def get_observation(self, physics):
        return collections.OrderedDict(goal=super().get_observation(physics)["goal"])


def goal_only(random=None, environment_kwargs=None, **options):
    return reach_avoid.environment(GoalOnly, random, environment_kwargs, **options)
