"""Placing a variant's episode start on its terrain, checked with MuJoCo itself.

The paper's flat arena needs none of this (its layouts are placed on the floor at z = 0 and
kept apart analytically). Elsewhere a sampled layout is lifted onto the terrain (a downward
ray at the robot's centre and around its footprint) and rejected if, after ``mj_forward``,
any robot geom touches a scene geom (floor, terrain, walls, obstacles of any height).
"""

from __future__ import annotations

import math

import mujoco as mj

SPAWN_LIFT = 0.005
"""Metres between the robot's lowest point and the terrain when placed (it drops onto it)."""
FOOTPRINT_POINTS = 8


def _around(x, y, radius):
    yield x, y
    for k in range(FOOTPRINT_POINTS):
        a = 2 * math.pi * k / FOOTPRINT_POINTS
        yield x + radius * math.cos(a), y + radius * math.sin(a)


def place(physics, layout, goal_xy) -> bool:
    """Set ``layout`` on the terrain; True if the robot starts free of every scene geom."""
    physics.set_layout(layout, goal_xy=goal_xy)
    ids = physics._ids()
    x, y = layout.robot_xy
    ground = max(physics.surface_height(px, py)
                 for px, py in _around(x, y, physics.robot_radius()))
    physics.data.qpos[ids["qpos"] + 2] = ground + physics.home_height + SPAWN_LIFT
    ox, oy = layout.obstacle_xy
    physics.data.mocap_pos[ids["obstacle_mocap"], 2] = min(  # standing on the terrain
        physics.surface_height(px, py) for px, py in _around(ox, oy, physics.obstacle_radius()))
    gx, gy = physics.goal_xy()
    physics.data.mocap_pos[ids["goal_mocap"], 2] = physics.surface_height(gx, gy)
    mj.mj_forward(physics.model.ptr, physics.data.ptr)
    return physics.robot_contacts(physics.scene_geom_mask()) == 0
