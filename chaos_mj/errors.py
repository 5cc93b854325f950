"""The one exception type that the CLI turns into a clean error line."""


class UserError(Exception):
    """Bad input from the user (config, flags, files): reported as one line, exit code 2."""
