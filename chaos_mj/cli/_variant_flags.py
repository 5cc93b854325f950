"""``--robot NAME|PATH`` and ``--scene NAME|PATH``: the flags of every command that builds a
task, shorthand for ``--task-option robot=...`` / ``scene=...`` (``chaos-mj variants``
lists the shipped names)."""

from __future__ import annotations


def add(parser, allow_changed: bool = False) -> None:
    parser.add_argument("--robot", metavar="NAME|PATH", default=None,
                        help="robot variant: a shipped name (chaos-mj variants) or an MJCF path")
    parser.add_argument("--scene", metavar="NAME|PATH", default=None,
                        help="scene variant: a shipped name (chaos-mj variants) or an MJCF path")
    if allow_changed:
        parser.add_argument("--allow-changed-model", action="store_true",
                            help="use a run whose model files changed since it was made")


def options(args) -> dict:
    """The task options the flags give (none when not given)."""
    return {name: getattr(args, name) for name in ("robot", "scene")
            if getattr(args, name, None) is not None}
