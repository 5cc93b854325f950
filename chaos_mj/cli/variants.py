"""``chaos-mj variants``: the shipped robots and scenes, one name a line with what it is."""

from __future__ import annotations

NAME = "variants"
HELP = "list the shipped robot and scene variants (names for --robot and --scene)"


def add_arguments(parser):
    pass


def run(args) -> int:
    from chaos_mj import assets
    from chaos_mj.tasks import variants  # noqa: F401 (imports the task package)

    for title, names, describe, default in (
            ("robots", variants.robot_names(), variants.describe_robot, assets.DEFAULT_ROBOT),
            ("scenes", variants.scene_names(), variants.describe_scene, assets.DEFAULT_SCENE)):
        print(f"{title}:")
        width = max(map(len, names))
        for name in names:
            mark = " (default)" if name == default else ""
            print(f"  {name:<{width}}  {describe(name)}{mark}")
    return 0
