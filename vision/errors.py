"""The vision stack's exceptions."""

from common.errors import Error


class VisionError(Error):
    """Base of every error the vision stack raises."""


class ConfigError(VisionError, ValueError):
    """A configuration file is unreadable, malformed or out of bounds.

    The message names the file, the field and how to fix it.
    """
