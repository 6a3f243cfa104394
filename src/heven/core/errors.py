"""Errors that HEVEN raises on purpose. The CLI turns each into one line and exit code 2."""


class HevenError(Exception):
    """Base of every error that HEVEN raises for bad input or an unusable resource."""


class InputError(HevenError, ValueError):
    """A value given by the user (a name, a seed, a query) is not acceptable."""


class ConfigError(InputError):
    """A configuration file or override is malformed or names an unknown field."""


class SceneFormatError(InputError):
    """A scene file is malformed; the message names the file, the field and the reason."""

    def __init__(self, source: str, field: str, reason: str) -> None:
        self.source, self.field, self.reason = source, field, reason
        super().__init__(f"{source}: {field}: {reason}")
