"""Sub-commands of the ``chaos-mj`` CLI, one module each.

Every module here defines ``NAME`` (the sub-command), ``HELP`` (one line),
``add_arguments(parser)`` and ``run(args) -> int``. The CLI discovers them, so
adding a command means adding a module, nothing else.
"""
