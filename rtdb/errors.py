"""The real-time database's one error type."""


class RtdbError(Exception):
    """Bad declaration, a block created with another one, a value that does not fit."""
