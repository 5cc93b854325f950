"""Errors raised by the task package for bad input (options, actions, robot files)."""

from chaos_mj.errors import UserError


class TaskError(UserError, ValueError):
    """Bad task input: an unknown task or option, an ill-formed action, an unusable MJCF.

    A UserError, so the command line reports it as one line; a ValueError for code that
    treats bad values generically."""
