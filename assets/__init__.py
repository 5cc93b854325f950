"""MJCF models shipped with chaos_mj.

A scene (``scene.xml``) is the reach-avoid arena; it includes a robot file
(``two_wheeled.xml``). The robot contract that lets another robot file drop into the
arena (body, geom, site, actuator and camera names, geom groups) is the comment at the
top of ``two_wheeled.xml``; pass a variant with
``tasks.load("reach_avoid", robot_xml="my_robot.xml")``.
"""

from pathlib import Path

ASSET_DIR = Path(__file__).resolve().parent
SCENE_XML = ASSET_DIR / "scene.xml"
DEFAULT_ROBOT_XML = ASSET_DIR / "two_wheeled.xml"
