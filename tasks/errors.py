"""Errors raised by the task package for bad input (options, actions, robot files)."""


class TaskError(ValueError):
    """Bad task input: an unknown task or option, an ill-formed action, an unusable MJCF."""
