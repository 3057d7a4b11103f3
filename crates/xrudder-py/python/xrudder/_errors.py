"""The exceptions of the xrudder package (raised by its native module too)."""

from typing import Optional


class XrudderError(Exception):
    """A failure of xrudder that is not about its input: a design the numerics refused, a
    run that cannot start."""


class XrudderInputError(XrudderError, ValueError):
    """A bad input: a file that cannot be read or parsed, or a key or argument with a bad
    value.

    Attributes:
        file: the file concerned (None for a function argument).
        key: the dotted TOML key or the argument name (None when the whole file is bad).
        reason: what is wrong.
    """

    def __init__(
        self,
        message: str,
        file: Optional[str] = None,
        key: Optional[str] = None,
        reason: Optional[str] = None,
    ) -> None:
        super().__init__(message)
        self.file = file
        self.key = key
        self.reason = reason if reason is not None else message
