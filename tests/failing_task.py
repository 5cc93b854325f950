"""A task whose episodes cannot start (its layout sampler always fails), for tests."""

from chaos_mj.tasks import reach_avoid
from chaos_mj.tasks.errors import TaskError


class NoRoom(reach_avoid.ReachAvoid):
    def sample_layout(self, physics):
        raise TaskError("could not place robot, goal and obstacle without overlap")


def no_room(random=None, environment_kwargs=None, **options):
    return reach_avoid.environment(NoRoom, random, environment_kwargs, **options)
