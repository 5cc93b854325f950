"""The Gymnasium interface of reach_avoid (tasks/gym_env.py): spaces, checker, seeding, ends."""

import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from chaos_mj import tasks
from chaos_mj.tasks.gym_env import ENV_ID, make_reach_avoid
from chaos_mj.tasks.reach_avoid import Layout

FORWARD = np.array([0.5, 0.5])


def make(**options):
    return gymnasium.make(ENV_ID, **options)


def rollout(env, seed, actions):
    """Observations, rewards and ends of one seeded episode under a fixed action sequence."""
    obs, _ = env.reset(seed=seed)
    observations, rewards, ends = [obs], [], []
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        ends.append((terminated, truncated))
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards), ends


def test_registered_on_import_of_tasks():
    assert ENV_ID == tasks.GYM_ENV_ID
    assert ENV_ID in gymnasium.registry


def test_spaces_are_one_flat_box_and_the_wheel_commands():
    env = make()
    # a goal cell can read up to the goal-drive floor (6 by default), an obstacle cell to 1
    high = np.r_[np.full(72, 6.0), np.ones(72)]
    assert env.observation_space == gymnasium.spaces.Box(0.0, high, (144,), np.float64)
    assert make(goal_drive_floor=3.0).observation_space.high.max() == 3.0
    assert make(goal_drive_floor=0.0).observation_space == gymnasium.spaces.Box(
        0.0, 1.0, (144,), np.float64)
    assert env.action_space == gymnasium.spaces.Box(-0.5, 0.5, (2,), np.float64)
    obs, info = env.reset(seed=0)
    assert obs.shape == (144,) and env.observation_space.contains(obs)
    assert info["step_facts"]["contact_steps"] is False


def test_goal_cells_come_first_then_obstacle_cells():
    env = make()
    obs, _ = env.reset(seed=1)
    dm_obs = env.unwrapped._env.task.get_observation(env.unwrapped._env.physics)
    np.testing.assert_array_equal(obs[:72], dm_obs["goal"])
    np.testing.assert_array_equal(obs[72:], dm_obs["obstacle"])


def test_options_pass_through_to_tasks_load():
    env = make(obstacle_radius=2.0, time_limit_steps=7)
    assert env.unwrapped._env.task.config.obstacle_radius == 2.0
    _, _, ends = rollout(env, seed=0, actions=[np.zeros(2)] * 20)
    assert len(ends) == 7
    with pytest.raises(tasks.TaskError, match="unknown reach_avoid option"):
        make(no_such_option=1)


def test_passes_gymnasium_env_checker():
    env = make(time_limit_steps=30)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the "wrapped env" notice for the second call
        check_env(env.unwrapped, skip_render_check=True)
        check_env(env, skip_render_check=True)


def test_same_seed_same_observations_different_seed_different_layout():
    rng = np.random.default_rng(0)
    actions = list(rng.uniform(-0.5, 0.5, size=(25, 2)))
    env_a, env_b = make(time_limit_steps=100), make(time_limit_steps=100, seed=99)
    obs_a, rew_a, _ = rollout(env_a, seed=5, actions=actions)
    obs_b, rew_b, _ = rollout(env_b, seed=5, actions=actions)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(rew_a, rew_b)
    # Unseeded resets continue the seeded generator: the second episode repeats too.
    np.testing.assert_array_equal(env_a.reset()[0], env_b.reset()[0])
    obs_c, _, _ = rollout(env_a, seed=6, actions=actions)
    assert not np.array_equal(obs_a[0], obs_c[0])


def test_terminated_at_the_goal():
    env = make()
    env.reset(seed=0)
    # Robot 2.5 below the goal centre (0, 8), facing it: reaches within 1.5 in ~7 steps.
    env.unwrapped._env.task.fixed_layout = Layout((0.0, 5.5), math.pi / 2, (8.0, -8.0))
    _, rewards, ends = rollout(env, seed=0, actions=[FORWARD] * 50)
    assert ends[-1] == (True, False)
    assert rewards[-1] == pytest.approx(0.8)
    assert len(ends) < 20


def test_truncated_at_the_time_limit():
    env = make(time_limit_steps=5)
    env.reset(seed=0)
    env.unwrapped._env.task.fixed_layout = Layout((-8.0, -8.0), 0.0, (8.0, -8.0))
    _, _, ends = rollout(env, seed=0, actions=[np.zeros(2)] * 50)
    assert ends == [(False, False)] * 4 + [(False, True)]


def test_obstacle_contact_in_info_and_penalty():
    env = make()
    env.reset(seed=0)
    # Robot 2.5 from the obstacle centre (radius 1.5 + 0.5), driving at it.
    env.unwrapped._env.task.fixed_layout = Layout((-5.0, -5.0), 0.0, (-2.5, -5.0))
    env.reset()
    for _ in range(20):
        _, reward, _, _, info = env.step(FORWARD)
        if info["step_facts"]["contact_steps"]:
            assert reward == pytest.approx(-0.1)
            break
    else:
        pytest.fail("the robot never touched the obstacle")


def test_rgb_array_render_shows_the_top_camera():
    env = make_reach_avoid(render_mode="rgb_array", render_kwargs=dict(width=64, height=64))
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (64, 64, 3) and frame.dtype == np.uint8
    assert env.metadata["render_modes"] == ["rgb_array"]
    with pytest.raises(tasks.TaskError, match="render_mode"):
        make_reach_avoid(render_mode="human")


def test_seed_option_gives_the_layouts_of_tasks_load():
    """make(seed=s) and unseeded resets follow tasks.load(seed=s): what compare.py relies on
    to start PPO's episodes from the actor-critics' layouts."""
    gym_env, dm_env = make(seed=11), tasks.load("reach_avoid", seed=11)
    for _ in range(3):
        gym_env.reset()
        dm_env.reset()
        assert gym_env.unwrapped._env.task.last_layout == dm_env.task.last_layout
