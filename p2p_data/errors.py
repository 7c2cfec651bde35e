"""The error a user can act on: bad input, a bad path, a config that does not fit.

Raised anywhere in the package; the command-line entry points catch it and print its message
as one line with a non-zero exit, never a traceback. Its message names the problem and what to
do about it.
"""


class UserError(Exception):
    """A problem in what the user asked for; the message says what and how to fix it."""


class ConfigError(UserError, ValueError):
    """A config value out of its range or of the wrong type."""
