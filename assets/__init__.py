"""MJCF models shipped with chaos_mj, in MuJoCo Menagerie's layout.

``robots/<name>/``: one robot per folder, its MJCF ``<name>.xml`` (plus any meshes or
textures it references) and a ``README.md`` stating the robot contract it keeps and its
measured kinematics. ``scenes/<name>.xml``: one arena per file; its single ``<include>`` is
the robot slot, pointed at the chosen robot when the model is composed. The contracts are
in docs/variants.md; ``chaos-mj variants`` lists what is shipped.

    tasks.load("reach_avoid", robot="four_wheeled", scene="terrain")
"""

from pathlib import Path

ASSET_DIR = Path(__file__).resolve().parent
ROBOTS_DIR = ASSET_DIR / "robots"
SCENES_DIR = ASSET_DIR / "scenes"
DEFAULT_ROBOT = "two_wheeled"
DEFAULT_SCENE = "arena"
SCENE_XML = SCENES_DIR / f"{DEFAULT_SCENE}.xml"
DEFAULT_ROBOT_XML = ROBOTS_DIR / DEFAULT_ROBOT / f"{DEFAULT_ROBOT}.xml"
