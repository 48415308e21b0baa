"""The one exception type every loader raises for bad input."""

from __future__ import annotations

__all__ = ["DataError"]


class DataError(ValueError):
    """Bad input data: names the file or argument, what was expected, what was found."""
