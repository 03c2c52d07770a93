"""The real-time database's one error type."""

from common.errors import Error


class RtdbError(Error):
    """Bad declaration, a block created with another one, a value that does not fit."""
