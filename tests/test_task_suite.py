"""Every registered task (and the toy task defined outside the package), as dm_control's
suite_test checks its domains: specs are honoured, the interface of chaos_mj.tasks.base is
consistent, and the same seed gives the same trajectory."""

import unittest
from pathlib import Path

import numpy as np
import pytest
from dm_env import test_utils

from chaos_mj import tasks
from chaos_mj.tasks.base import ArenaTask, ChaosTask

TOY = f"{Path(__file__).with_name('toy_goal_only.py')}:goal_only"
ALL = list(tasks.ALL_TASKS) + [TOY]
SHORT = {"time_limit_steps": 40}


def rollout(name, seed, steps=25):
    env = tasks.load(name, seed=seed, **SHORT)
    rng = np.random.default_rng(0)
    spec = env.action_spec()
    ts = env.reset()
    observations = [env.task.flat_observation(ts.observation)]
    for _ in range(steps):
        ts = env.step(rng.uniform(spec.minimum, spec.maximum))
        observations.append(env.task.flat_observation(ts.observation))
        if ts.last():
            ts = env.reset()
    return np.array(observations), env


@pytest.mark.parametrize("name", ALL)
def test_observations_actions_and_facts_honour_the_specs(name):
    env = tasks.load(name, seed=0, **SHORT)
    assert isinstance(env.task, ChaosTask)
    spec = env.observation_spec()
    size = sum(int(np.prod(s.shape)) for s in spec.values())
    ts = env.reset()
    for _ in range(5):
        for key, value in ts.observation.items():
            spec[key].validate(value)
        flat = env.task.flat_observation(ts.observation)
        assert flat.shape == (size,) and flat.dtype == np.float64
        assert len(env.task.step_facts()) == len(env.task.EPISODE_FACTS)
        ts = env.step(np.zeros(env.action_spec().shape))
    columns = [fact.column for fact in env.task.EPISODE_FACTS]
    assert len(set(columns)) == len(columns) and sum(f.success for f in env.task.EPISODE_FACTS) <= 1
    assert env.task.time_limit_steps == SHORT["time_limit_steps"]


@pytest.mark.parametrize("name", ALL)
def test_same_seed_same_trajectory_other_seed_other(name):
    first, env = rollout(name, seed=3)
    second, _ = rollout(name, seed=3)
    other, _ = rollout(name, seed=4)
    np.testing.assert_array_equal(first, second)
    assert not np.array_equal(first, other)
    if isinstance(env.task, ArenaTask):
        assert env.task.last_layout is not None


@pytest.mark.parametrize("name", ALL)
def test_dm_env_conformance(name):
    class Conformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
        def make_object_under_test(self):
            return tasks.load(name, seed=0, **SHORT)

        def make_action_sequence(self):
            spec = self.environment.action_spec()
            rng = np.random.default_rng(1)
            for _ in range(60):
                yield rng.uniform(spec.minimum, spec.maximum)

    result = unittest.TestResult()
    unittest.defaultTestLoader.loadTestsFromTestCase(Conformance).run(result)
    assert result.testsRun >= 4 and result.wasSuccessful(), result.failures + result.errors
