"""The error of configuration: a scenario, study or population table that cannot be
loaded (``mtbsim`` prints its message as one line and exits with status 2)."""


class ConfigError(ValueError):
    """A scenario that cannot be loaded; the message names the key and the problem."""
