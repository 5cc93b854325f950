"""MJCF models shipped with chaos_mj.

A scene (``scene.xml``) is the reach-avoid arena; it includes a robot file
(``two_wheeled.xml``). See ``assets/README.md`` for the robot contract that
lets another robot file drop into the arena.
"""

from pathlib import Path

ASSET_DIR = Path(__file__).resolve().parent
SCENE_XML = ASSET_DIR / "scene.xml"
DEFAULT_ROBOT_XML = ASSET_DIR / "two_wheeled.xml"
