"""Time the reach_avoid task's env.step against the bare MuJoCo work it has to do.

The bare loop does exactly the physics and sensing of one control step: the same number of
mj_step substeps and the two masked mj_multiRay calls of the visual sensors, on the same
model, with nothing else. The ratio env.step / bare is what the task's Python layer
(dm_control's Environment, action checks, rewards, observation packing) costs on top.

    python scripts/bench_env.py [--steps 20000] [--repeats 5]

Both loops run the same actions from the same episode layouts on the same model, timed
step by step in the same run, interleaved, taking the best of the repeats, because this
machine is shared and noisy.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from chaos_mj import tasks
from chaos_mj.tasks.reach_avoid import GOAL_GROUP, OBSTACLE_GROUP


def env_loop(env, actions):
    """Seconds per env.step; also returns {step index: layout} of the episodes it started."""
    total, starts = 0.0, {}
    env.reset()
    starts[0] = env.task.last_layout
    for i, action in enumerate(actions):
        start = time.perf_counter()
        ts = env.step(action)
        total += time.perf_counter() - start
        if ts.last():  # restart outside the timing
            env.reset()
            starts[i + 1] = env.task.last_layout
    return total / len(actions), starts


def bare_loop(env, actions, starts) -> float:
    """Seconds per control step of mj_step x n_sub_steps + two masked mj_multiRay calls.

    Episodes restart from the same layouts at the same steps as in env_loop, so both loops
    simulate the same trajectories (contacts, and so mj_step's cost, depend on the state).
    """
    physics = env.physics
    model, data = physics.model.ptr, physics.data.ptr
    n_sub = env._n_sub_steps
    vision = env.task._vision
    site = model.site("sensor").id
    robot = model.body("robot").id
    vec = vision.ray_directions(0.0).reshape(-1).copy()
    masks = []
    for group in (GOAL_GROUP, OBSTACLE_GROUP):
        mask = np.zeros(mujoco.mjNGROUP, np.uint8)
        mask[group] = 1
        masks.append(mask)
    geomid = np.zeros(vision.n_rays, np.int32)
    dist = np.zeros(vision.n_rays)
    low, high = model.actuator_ctrlrange.T
    controls = (low + high) / 2 + (high - low) * actions  # mapped outside the timing
    total = 0.0
    for i, ctrl in enumerate(controls):
        if i in starts:
            with physics.reset_context():
                physics.set_layout(starts[i], goal_xy=env.task.config.goal_position)
        start = time.perf_counter()
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, n_sub)
        for mask in masks:
            mujoco.mj_multiRay(model, data, data.site_xpos[site], vec, mask, 1, robot,
                               geomid, dist, None, vision.n_rays, vision.sensor_range)
        total += time.perf_counter() - start
    return total / len(actions)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    env = tasks.load("reach_avoid", seed=0)
    actions = np.random.default_rng(0).uniform(-0.5, 0.5, size=(args.steps, 2))
    warm = actions[:500]
    bare_loop(env, warm, env_loop(env, warm)[1])

    env_times, bare_times = [], []
    for _ in range(args.repeats):
        seconds, starts = env_loop(env, actions)
        env_times.append(seconds)
        bare_times.append(bare_loop(env, actions, starts))
    env_us, bare_us = min(env_times) * 1e6, min(bare_times) * 1e6
    print(f"substeps per control step: {env._n_sub_steps}, rays per sensor: {env.task._vision.n_rays}")
    print(f"env.step        {env_us:8.1f} us")
    print(f"bare MuJoCo     {bare_us:8.1f} us  (mj_step x {env._n_sub_steps} + 2 x mj_multiRay)")
    print(f"ratio           {env_us / bare_us:8.2f}x  (target <= 1.2x)")


if __name__ == "__main__":
    main()
