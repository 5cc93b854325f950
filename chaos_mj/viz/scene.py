"""Drawing one frame headless: the offscreen OpenGL context, the path in the scene, text.

`SceneRenderer` renders a camera of a physics into a reused buffer (EGL through Mesa's
llvmpipe on a machine without a GPU); `Trail` and `add_trail_to_scene` draw the robot's path
inside the 3D scene; `draw_text_block` writes the overlay. A failure to get an OpenGL context
is one clear line (`RenderBackendError`).
"""

from __future__ import annotations

import math
import os
from typing import Any, Sequence

# Headless by default. MuJoCo and dm_control pick their OpenGL backend when first imported,
# so this must run before either is (chaos_mj/__init__.py does the same; a user's own
# MUJOCO_GL, e.g. osmesa or glfw, wins).
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from PIL import ImageDraw, ImageFont  # noqa: E402

from chaos_mj.errors import UserError  # noqa: E402

TRAIL_RGBA = np.array([0.55, 0.15, 0.85, 1.0], dtype=np.float32)  # purple: not goal/obstacle
START_RGBA = np.array([1.0, 1.0, 1.0, 1.0], dtype=np.float32)
START_RADIUS = 0.15  # white sphere where the episode started
TRAIL_HEIGHT = 0.03  # just above the floor, under the chassis
TRAIL_SPACING = 0.05  # metres between trail points; turning on the spot adds none
MAX_TRAIL_POINTS = 400


class RenderBackendError(UserError):
    """No offscreen OpenGL context could be made (no EGL display, missing libraries, ...)."""


def backend_error(exc: BaseException) -> RenderBackendError:
    """One line naming the backend, what failed and how to fix it."""
    wanted = os.environ.get("MUJOCO_GL", "")
    what = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    loaded = _loaded_backend()
    if loaded and wanted.lower() in ("egl", "osmesa", "glfw") and wanted.lower() != loaded:
        # mujoco was imported (and chose its backend) before MUJOCO_GL was set
        return RenderBackendError(
            f"cannot render offscreen: mujoco was imported with the {loaded} backend before "
            f"MUJOCO_GL={wanted} took effect ({what}); set MUJOCO_GL=egl in the environment "
            "or import chaos_mj before mujoco")
    return RenderBackendError(
        f"cannot render offscreen with MUJOCO_GL={wanted} ({what}); for headless rendering "
        "install EGL and Mesa (apt-get install libegl1 libgl1-mesa-dri) and use MUJOCO_GL=egl, "
        "or install OSMesa (apt-get install libosmesa6) and set MUJOCO_GL=osmesa")


def _loaded_backend() -> str | None:
    """The OpenGL backend mujoco's renderer actually loaded: "egl", "osmesa", "glfw"..."""
    import sys

    gl_context = sys.modules.get("mujoco.rendering.classic.gl_context")
    module = getattr(getattr(gl_context, "GLContext", None), "__module__", "")
    return module.rsplit(".", 1)[-1] if module.startswith("mujoco.") else None


try:  # dm_control (imported by the tasks) opens the EGL display at import time
    import mujoco
    from chaos_mj import tasks  # noqa: F401
except Exception as _exc:  # ImportError: no display; RuntimeError: bad MUJOCO_GL; ...
    raise backend_error(_exc) from None


# ---------------------------------------------------------------------------- trail

class Trail:
    """The robot's path as points at least ``spacing`` apart, at most MAX_TRAIL_POINTS.

    When full, every other point is dropped and the spacing doubles: older points keep
    their places (no flicker from resampling) and the cost per frame stays bounded.
    """

    def __init__(self, start_xy, spacing: float = TRAIL_SPACING):
        self.spacing = spacing
        self.points = [(float(start_xy[0]), float(start_xy[1]))]

    def add(self, xy) -> None:
        if math.dist(self.points[-1], xy) >= self.spacing:
            self.points.append((float(xy[0]), float(xy[1])))
            if len(self.points) > MAX_TRAIL_POINTS:
                self.points = self.points[::2]
                self.spacing *= 2


def add_trail_to_scene(scene, points_xy: Sequence, line_width: float = 3.0) -> int:
    """Append the path as line segments and a start marker to ``scene``; returns geoms added.

    Called after update_scene, which rebuilds the geom list each frame. Lines rather than
    capsules: on llvmpipe a capsule costs about 0.3 ms to draw, a line almost nothing.
    Never writes past scene.maxgeom: a path longer than the free geoms allow is thinned.
    """
    free = scene.maxgeom - scene.ngeom
    if free < 1 or not points_xy:
        return 0
    points = np.empty((len(points_xy), 3))
    points[:, :2] = points_xy
    points[:, 2] = TRAIL_HEIGHT
    _add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, START_RGBA,
              size=np.array([START_RADIUS, 0.0, 0.0]), pos=points[0])
    free -= 1
    if len(points) < 2 or free < 1:
        return 1
    if len(points) - 1 > free:  # keep both ends, drop evenly in between
        points = points[np.linspace(0, len(points) - 1, free + 1).round().astype(int)]
    line = mujoco.mjtGeom.mjGEOM_LINE
    for start, end in zip(points[:-1], points[1:]):
        mujoco.mjv_connector(_add_geom(scene, line, TRAIL_RGBA), line, line_width, start, end)
    return len(points)  # segments + start marker


_ZERO3, _EYE9 = np.zeros(3), np.eye(3).ravel()


def _add_geom(scene, geom_type, rgba, size=_ZERO3, pos=_ZERO3):
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, geom_type, size, pos, _EYE9, rgba)
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1
    return geom


# ---------------------------------------------------------------------------- rendering

def scene_option(geom_groups: Sequence[int] = ()) -> "mujoco.MjvOption":
    """MuJoCo's default visibility plus `geom_groups` (a task's RENDER_GEOM_GROUPS: groups
    that only its sensors see otherwise)."""
    option = mujoco.MjvOption()
    for group in geom_groups:
        option.geomgroup[group] = 1
    return option


def open_renderer(model, width: int, height: int) -> "mujoco.Renderer":
    """mujoco.Renderer, with a failure to get an OpenGL context as one clear line."""
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except ValueError as exc:  # size beyond the offscreen buffer (checked earlier too)
        raise UserError(str(exc).splitlines()[0]) from None
    except Exception as exc:  # mujoco.FatalError, GL errors: no usable context
        raise backend_error(exc) from None


class SceneRenderer:
    """One offscreen renderer and scene for one physics, reused for every frame."""

    def __init__(self, physics, options, geom_groups: Sequence[int] = ()):
        self._model, self._data = physics.model.ptr, physics.data.ptr
        self._options = options
        # Read when the OpenGL context is made; a visual setting only, physics is unaffected.
        self._model.vis.quality.offsamples = 4 if options.antialias else 0
        self._renderer = open_renderer(self._model, options.width, options.height)
        self._scene_option = scene_option(geom_groups)
        self._pixels = {camera: np.empty((options.height, options.width, 3), np.uint8)
                        for camera in options.cameras}
        self._line_width = max(2.0, options.height / 80)  # pixels: 3 at 240 rows

    def render(self, camera: str, trail_points=None) -> np.ndarray:
        """The camera's view now; the returned buffer is reused by the next call."""
        renderer = self._renderer
        renderer.update_scene(self._data, camera=camera, scene_option=self._scene_option)
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self._options.shadows
        if trail_points is not None:
            add_trail_to_scene(renderer.scene, trail_points, self._line_width)
        return renderer.render(out=self._pixels[camera])

    def close(self) -> None:
        self._renderer.close()


# ---------------------------------------------------------------------------- overlay

_FONTS: dict[int, Any] = {}


def _font(size: int):
    if size not in _FONTS:
        try:
            _FONTS[size] = ImageFont.load_default(size=size)  # scalable with FreeType
        except (TypeError, ImportError, OSError):
            _FONTS[size] = ImageFont.load_default()
    return _FONTS[size]


def draw_text_block(draw: ImageDraw.ImageDraw, xy, lines, size: int) -> None:
    """Lines of (text, colour), outlined in black so they read on any background."""
    font = _font(size)
    x, y = xy
    for text, colour in lines:
        draw.text((x, y), text, fill=colour, font=font, stroke_width=max(1, size // 10),
                  stroke_fill=(0, 0, 0))
        y += int(size * 1.25)
