"""dm_control tasks of chaos_mj and their registry.

    env = tasks.load("reach_avoid", seed=0, obstacle_radius=2.0)

Depends on mujoco, dm_control and the MJCF in ``assets``; never on the learner.
"""

import os as _os

# Headless by default: dm_control picks its rendering backend when first imported.
_os.environ.setdefault("MUJOCO_GL", "egl")

from chaos_mj.tasks import reach_avoid  # noqa: E402
from chaos_mj.tasks.errors import TaskError  # noqa: E402

_DOMAINS = {"reach_avoid": reach_avoid}

# name -> factory, gathered from every domain module's TaggedTasks.
_FACTORIES = {name: factory for module in _DOMAINS.values() for name, factory in module.SUITE.items()}
ALL_TASKS = tuple(sorted(_FACTORIES))


def load(name: str, seed=None, environment_kwargs=None, **options):
    """Build the task ``name`` with its ``options``; ``seed`` seeds the task's generator."""
    if name not in _FACTORIES:
        raise TaskError(f"unknown task {name!r}; available: {', '.join(ALL_TASKS)}")
    return _FACTORIES[name](random=seed, environment_kwargs=environment_kwargs, **options)


__all__ = ["ALL_TASKS", "TaskError", "load"]

# Gymnasium: gymnasium.make("chaos_mj/ReachAvoid-v0", **options) (see tasks/gym_env.py).
# A string entry point, so shimmy is imported only when such an environment is made.
import gymnasium as _gymnasium  # noqa: E402

GYM_ENV_ID = "chaos_mj/ReachAvoid-v0"
if GYM_ENV_ID not in _gymnasium.registry:
    _gymnasium.register(id=GYM_ENV_ID, entry_point="chaos_mj.tasks.gym_env:make_reach_avoid")
