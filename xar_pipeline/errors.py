"""Errors raised on bad user input.

Every message names the field, the bad value and what is allowed, so the CLI can print it
as is, without a traceback.
"""

from __future__ import annotations


def shown(value: object, limit: int = 40) -> str:
    """``repr(value)`` cut to about ``limit`` characters, the one way an error quotes what the
    user gave: a 5,000-digit number or a huge value keeps the message one short line."""
    text = repr(value)
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(str(value))} characters)"


def clipped(text: str, limit: int = 200) -> str:
    """``text`` (a library's reason, a list of names) cut to ``limit`` characters."""
    return text if len(text) <= limit else f"{text[:limit]}..."


class XarError(Exception):
    """Base class of every error the user can fix by changing their input."""


class ManifestError(XarError):
    """A manifest has an unknown key, a value of the wrong type or an impossible layout."""


class LayoutError(XarError):
    """A room layout is impossible (an object off the grid, in a wall, or unreachable)."""


class RunFolderError(XarError):
    """A run folder is missing a file or holds one that cannot be read."""


class QueryError(XarError):
    """A user's query names an action or a state that does not exist."""


class AnswersError(XarError):
    """A user-study answers file (``xar analyze``) has a missing column or a malformed row."""
