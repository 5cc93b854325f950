"""The rooms task's physics and sensing (tasks/rooms.py): the closed door blocks the robot,
the button opens it and the robot then drives through to the goal, the door moves over
several steps, the same seed replays, and the memory variant hides the press."""

import math

import numpy as np
import pytest

from chaos_mj import tasks
from chaos_mj.tasks.rooms import DOOR_OPEN, RoomsLayout


def drive_to(env, target, max_steps=200, until=None):
    """Steer at ``target`` (a proportional heading controller) until within 0.15 m (or
    ``until(env)``); the time steps taken."""
    steps = []
    for _ in range(max_steps):
        x, y, heading = env.task.robot_pose(env.physics)
        if math.hypot(target[0] - x, target[1] - y) < 0.15 or until and until(env):
            break
        error = math.atan2(target[1] - y, target[0] - x) - heading
        error = math.atan2(math.sin(error), math.cos(error))
        forward = 0.4 * max(0.0, math.cos(error))
        turn = float(np.clip(0.6 * error, -0.25, 0.25))
        ts = env.step([forward - turn, forward + turn])
        steps.append(ts)
        if ts.last():
            break
    return steps


def placed(layout, **options):
    env = tasks.load("rooms", seed=0, **options)
    env.task.fixed_layout = layout
    env.reset()
    return env


def facts(env):
    return dict(zip((f.column for f in env.task.EPISODE_FACTS), env.task.step_facts()))


BUTTON_SOUTH = RoomsLayout((-4.0, 0.0), 0.0, ((-3.0, -2.0),))


def test_the_closed_door_blocks_the_robot():
    env = placed(BUTTON_SOUTH)
    drive_to(env, (2.0, 0.0), max_steps=80)
    x, _, _ = env.task.robot_pose(env.physics)
    assert x < -0.5  # stopped by the door's face at x = -0.06 (robot radius 0.5)
    assert not facts(env)["pressed"] and not facts(env)["passed"]


def test_the_button_opens_the_door_over_several_steps_and_the_robot_drives_through():
    env = placed(BUTTON_SOUTH)
    assert env.task.door_offsets(env.physics)[0] == 0
    drive_to(env, (-3.0, -2.0), until=lambda env: facts(env)["pressed"])
    offsets = [env.task.door_offsets(env.physics)[0]]  # on the press step: moving already
    for _ in range(5):  # the door slides on over the next steps
        env.step([0.0, 0.0])
        offsets.append(env.task.door_offsets(env.physics)[0])
    assert 0 < offsets[0] < offsets[1] < offsets[2] < DOOR_OPEN
    assert offsets[-1] == pytest.approx(DOOR_OPEN)
    door_body = env.physics.model.name2id("door_1", "body")
    assert env.physics.data.xpos[door_body, 1] == pytest.approx(DOOR_OPEN)  # the body moved
    drive_to(env, (-1.0, 0.0))
    steps = drive_to(env, (4.5, 0.0))
    assert facts(env)["passed"] and facts(env)["reached"]
    assert steps[-1].last() and steps[-1].reward == pytest.approx(0.8) and steps[-1].discount == 0


def test_a_small_button_reward_is_an_option():
    env = placed(BUTTON_SOUTH, button_reward=0.1)
    rewards = [ts.reward for ts in drive_to(env, (-3.0, -2.0))]  # on past the press, too
    assert sum(rewards) == pytest.approx(0.1) and max(rewards) == pytest.approx(0.1)


def test_the_same_seed_gives_the_same_trajectory():
    def poses(seed):
        env = tasks.load("rooms", seed=seed, time_limit_steps=60)
        env.reset()
        rng = np.random.default_rng(5)
        return np.array([(env.step(rng.uniform(-0.5, 0.5, 2)), env.task.robot_pose(env.physics))[1]
                         for _ in range(40)])

    np.testing.assert_array_equal(poses(7), poses(7))
    assert not np.array_equal(poses(7), poses(8))


@pytest.mark.parametrize("rooms", [2, 3])
def test_the_goal_is_seen_where_it_is_reached_in_every_episode(rooms):
    """Each reset puts mocap bodies back where the model has them: the goal the ring sees
    stays at the place the task tests for reaching it, so the same start gives the same
    input in the first episode and in a later one."""
    env = tasks.load("rooms", seed=0, rooms=rooms, time_limit_steps=20)
    env.task.fixed_layout = BUTTON_SOUTH if rooms == 2 else RoomsLayout(
        (-4.0, 0.0), 0.0, ((-3.0, -2.0), (3.0, -2.0)))
    first = env.task.flat_observation(env.reset().observation)
    for _ in range(5):
        env.step([0.5, 0.4])
    later = env.task.flat_observation(env.reset().observation)
    np.testing.assert_array_equal(first, later)
    goal = env.physics.named.data.geom_xpos["goal"][:2]
    np.testing.assert_allclose(goal, (6.0 * (rooms - 1.5) + 1.5, 0.0))
    # and the robot reaches it there: placed on the seen goal, the episode ends with success
    env.task.fixed_layout = None
    env.reset()
    env.physics.named.data.qpos["root"][:2] = goal
    ts = env.step([0.0, 0.0])
    assert ts.last() and ts.reward > 0 and facts(env)["reached"]


def test_the_wall_ring_can_have_its_own_range():
    def seen(**options):
        env = placed(BUTTON_SOUTH, **options)
        return env.task.get_observation(env.physics)

    default, same, short = seen(), seen(wall_range=20.0), seen(wall_range=3.0)
    for name in ("goal", "button", "walls"):
        np.testing.assert_array_equal(default[name], same[name])
    for name in ("goal", "button"):
        np.testing.assert_array_equal(default[name], short[name])
    # closeness 1 - d / range: a wall at d (the cell's mean) reads 1 - d / 3 on the short
    # ring, and nothing beyond 3 m (cells whose rays straddle 3 m left out)
    d = 20.0 * (1.0 - default["walls"])
    near, far = d < 2.7, d > 3.3
    assert near.sum() >= 5 and far.sum() >= 5
    np.testing.assert_allclose(short["walls"][near], 1.0 - d[near] / 3.0, atol=1e-9)
    assert not short["walls"][far].any()
    assert 0 < np.count_nonzero(short["walls"]) < np.count_nonzero(default["walls"]) == 72


def test_starts_and_buttons_are_drawn_in_the_first_room_apart():
    env = tasks.load("rooms", seed=1)
    for _ in range(200):
        env.reset()
        layout = env.task.last_layout
        assert -6 < layout.robot_xy[0] < 0 and -6 < layout.buttons[0][0] < 0
        assert math.dist(layout.robot_xy, layout.buttons[0]) >= 1.5
        assert not any(env.task.step_facts())


@pytest.mark.parametrize("memory", [False, True])
def test_the_memory_variant_hides_the_press_from_every_sensor(memory):
    """The same pose before and after the press: identical inputs with memory=true, a
    different wall sensor (the open doorway) in the plain task."""
    env = placed(BUTTON_SOUTH, memory=memory)
    pose = RoomsLayout((-3.0, 1.0), math.radians(-30), BUTTON_SOUTH.buttons)
    env.task.fixed_layout = pose
    before = env.task.flat_observation(env.reset().observation)
    drive_to(env, (-3.0, -2.0))
    for _ in range(6):
        env.step([0.0, 0.0])
    assert facts(env)["pressed"]
    physics = env.physics  # back to the start pose, the door open
    root = physics.model.jnt_qposadr[physics.model.name2id("root", "joint")]
    physics.data.qpos[root:root + 7] = env.physics.data.qpos[root:root + 7] * 0 + [
        -3.0, 1.0, physics.data.qpos[root + 2], math.cos(pose.heading / 2), 0, 0,
        math.sin(pose.heading / 2)]
    physics.forward()
    after = env.task.flat_observation(env.task.get_observation(physics))
    if memory:
        np.testing.assert_array_equal(before, after)
    else:
        walls = slice(144, 216)
        assert not np.array_equal(before[walls], after[walls])
        np.testing.assert_array_equal(before[:144], after[:144])  # goal and button as before


def test_three_rooms_need_both_buttons():
    layout = RoomsLayout((-4.0, 0.0), 0.0, ((-3.0, -2.0), (3.0, -2.0)))
    env = placed(layout, rooms=3)
    drive_to(env, (-3.0, -2.0))
    for target in ((-1.0, 0.0), (1.0, 0.0), (4.0, 0.0), (8.0, 0.0)):
        drive_to(env, target, max_steps=60)
    assert facts(env)["passed"] and not facts(env)["passed_2"]  # door 2 still closed
    drive_to(env, (3.0, -2.0))
    for _ in range(5):
        env.step([0.0, 0.0])
    drive_to(env, (5.0, 0.0))
    steps = drive_to(env, (10.5, 0.0))
    assert facts(env)["pressed_2"] and facts(env)["passed_2"] and steps[-1].last()


@pytest.mark.parametrize("options, message", [
    ({"rooms": 4}, "rooms option rooms must be 2 or 3"),
    ({"memory": "yes"}, "memory must be true or false"),
    ({"doors": 1}, "unknown rooms option"),
    ({"press_radius": 0}, "press_radius must be positive"),
    ({"wall_range": -1}, "wall_range must be a positive number or null"),
])
def test_bad_options_are_one_task_error(options, message):
    with pytest.raises(tasks.TaskError, match=message):
        tasks.load("rooms", **options)


def test_layouts_are_checked():
    env = tasks.load("rooms", seed=0)
    with pytest.raises(tasks.TaskError, match="outside room 1"):
        env.task.check_layout(env.task.layout_from_values([2, 0, 0, -3, 0]), env.physics)
    with pytest.raises(tasks.TaskError, match="a rooms layout is 5 finite numbers"):
        env.task.layout_from_values([1, 2])


def test_gymnasium_has_one_id_per_task_and_rooms_passes_check_env():
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    assert tasks.GYM_ENV_IDS["rooms"] == "chaos_mj/Rooms-v0"
    assert tasks.GYM_ENV_ID == tasks.GYM_ENV_IDS["reach_avoid"] == "chaos_mj/ReachAvoid-v0"
    assert set(tasks.GYM_ENV_IDS.values()) <= set(gymnasium.registry)
    env = gymnasium.make("chaos_mj/Rooms-v0", memory=True, time_limit_steps=30)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert obs.shape == (216,) and set(info["step_facts"]) == {"pressed", "passed", "reached",
                                                               "wall_steps"}
    for _ in range(30):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            break
    assert truncated and info["is_success"] is False


def test_an_episode_never_starts_pressed_even_within_reach_of_the_button():
    env = placed(RoomsLayout((-3.0, 0.0), 0.0, ((-3.0, 1.6),)), press_radius=3.0)
    assert not facts(env)["pressed"] and env.task.door_offsets(env.physics)[0] == 0
    env.step([0.0, 0.0])
    assert facts(env)["pressed"]


def test_the_door_s_motion_shows_in_the_render_camera():
    """The top camera (the videos' first view, with the task's geom groups): after a press
    the doorway's pixels change as the door slides away (about 12.6 pixels a metre here)."""
    from chaos_mj.tasks.gym_env import default_render_kwargs

    env = placed(RoomsLayout((-3.0, 0.0), 0.0, ((-3.0, 1.6),)), press_radius=3.0)
    view = {**default_render_kwargs(env), "width": 240, "height": 160}
    closed = env.physics.render(**view).astype(int)
    frames = []
    for _ in range(4):
        env.step([0.0, 0.0])
        frames.append(env.physics.render(**view).astype(int))
    doorway = (slice(60, 101), slice(117, 124))  # x = 0, y in [-1.6, 1.6], seen from (0, 0, 11)
    changed = [int((np.abs(frame - closed).sum(-1)[doorway] > 30).sum()) for frame in frames]
    assert changed[0] > 0 and changed[-1] > changed[0]  # it opens over the steps
    elsewhere = (slice(40, 70), slice(170, 190))  # room 2's far half: unchanged
    assert (np.abs(frames[-1] - closed).sum(-1)[elsewhere] == 0).all()


def test_the_rooms_scene_is_no_reach_avoid_scene():
    from chaos_mj.tasks import variants

    assert "rooms" not in variants.scene_names() and "arena" in variants.scene_names()
    with pytest.raises(tasks.TaskError, match="not a shipped scene"):
        tasks.load("reach_avoid", scene="rooms")


def test_the_four_wheeled_robot_keeps_the_contract_here_too():
    env = placed(BUTTON_SOUTH, robot="four_wheeled")
    drive_to(env, (-3.0, -2.0))
    assert facts(env)["pressed"]
