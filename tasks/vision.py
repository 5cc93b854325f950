"""Omnidirectional visual sensors made of masked MuJoCo rays.

Each sensor has ``n_cells`` cells of ``360 / n_cells`` degrees; cell 0 is centred on the
robot's heading and cells go counter-clockwise. A cell casts ``rays_per_cell`` horizontal
rays spread evenly across its window (so neighbouring rays, across cell borders too, are
``360 / (n_cells * rays_per_cell)`` degrees apart) and reads

    cell = mean over its rays of  max(0, 1 - d / sensor_range)   (0 where a ray hits nothing)

where ``d`` is the distance to the first geom of the sensor's geom group. The group mask
makes one sensor see only the goal and the other only the obstacle: walls, floor, the
robot itself and the other object are invisible to it.
"""

from __future__ import annotations

import math

import mujoco
import numba
import numpy as np


class OmniVision:
    """Several omnidirectional sensors sharing one ray fan, one ``mj_multiRay`` call each."""

    def __init__(self, model: mujoco.MjModel, body_exclude: int,
                 geom_groups: tuple[int, ...], n_cells: int = 72, rays_per_cell: int = 3,
                 sensor_range: float = 30.0):
        self._model = model
        self._body_exclude = body_exclude
        self.n_cells = n_cells
        self.rays_per_cell = rays_per_cell
        self.sensor_range = float(sensor_range)
        self.n_rays = n_cells * rays_per_cell

        cell_width = 2 * np.pi / n_cells
        offsets = (np.arange(rays_per_cell) - (rays_per_cell - 1) / 2) * cell_width / rays_per_cell
        angles = (np.arange(n_cells)[:, None] * cell_width + offsets[None, :]).ravel()
        # Ray directions in the robot's frame, as rows (cos a, sin a).
        self._local = np.stack([np.cos(angles), np.sin(angles)], axis=1)

        self._masks = []
        for group in geom_groups:
            mask = np.zeros(mujoco.mjNGROUP, dtype=np.uint8)
            mask[group] = 1
            self._masks.append(mask)
        # Buffers reused every step: this runs once per control step of every episode.
        self._vec = np.zeros((self.n_rays, 3))
        self._geomid = np.zeros(self.n_rays, dtype=np.int32)
        self._dist = np.zeros((len(geom_groups), self.n_rays))

    def ray_directions(self, yaw: float) -> np.ndarray:
        """World-frame unit vectors of every ray (n_rays x 3) for a robot heading ``yaw``."""
        _rotate_rays(self._local, math.cos(yaw), math.sin(yaw), self._vec)
        return self._vec

    def read(self, data: mujoco.MjData, origin: np.ndarray, yaw: float) -> np.ndarray:
        """Cell values of every sensor, shape (n_sensors, n_cells), each in [0, 1].

        ``origin`` is the sensor's world position and ``yaw`` the robot's heading.
        """
        vec = self.ray_directions(yaw).reshape(-1)
        dist = self._dist
        for row, mask in zip(dist, self._masks):
            mujoco.mj_multiRay(self._model, data, origin, vec, mask, 1, self._body_exclude,
                               self._geomid, row, None, self.n_rays, self.sensor_range)
        cells = np.empty((len(self._masks), self.n_cells))
        _cells_from_distances(dist, self.sensor_range, self.rays_per_cell, cells)
        return cells


# Two small kernels: as numpy expressions they cost ~1 us a call each on this hardware,
# which would be most of the task's overhead over the bare MuJoCo work.
@numba.njit(cache=True)
def _rotate_rays(local, c, s, vec):
    """vec[r] = (c x - s y, s x + c y, 0) for each local direction (x, y) = local[r]."""
    for r in range(local.shape[0]):
        x, y = local[r, 0], local[r, 1]
        vec[r, 0] = c * x - s * y
        vec[r, 1] = s * x + c * y
        vec[r, 2] = 0.0


@numba.njit(cache=True)
def _cells_from_distances(dist, sensor_range, rays_per_cell, cells):
    """cells[g, i] = mean over the cell's rays of (1 - d / range) on a hit (d >= 0), 0 on a miss."""
    for g in range(cells.shape[0]):
        for i in range(cells.shape[1]):
            total = 0.0
            for r in range(i * rays_per_cell, (i + 1) * rays_per_cell):
                d = dist[g, r]
                if d >= 0.0:
                    total += 1.0 - d / sensor_range
            cells[g, i] = total / rays_per_cell
