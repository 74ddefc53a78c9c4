"""Errors raised on bad user input.

Every message names the field, the bad value and what is allowed, so the CLI can print it
as is, without a traceback.
"""

from __future__ import annotations

import reprlib


def shown(value: object, limit: int = 40) -> str:
    """``repr(value)`` cut to about ``limit`` characters, the one way an error quotes what the
    user gave: a 5,000-digit number or a huge value keeps the message one short line. Built
    by :mod:`reprlib`, which looks at no more of a value than it shows: a list of aliases of
    one long string, or a deeply nested value, costs nothing to quote."""
    short = reprlib.Repr()  # keyword arguments only from Python 3.12
    short.maxlevel, short.maxlist, short.maxtuple, short.maxdict = 3, 4, 4, 4
    short.maxstring = short.maxother = short.maxlong = 4 * limit
    try:
        text = short.repr(value)
    except ValueError:  # an int past Python's 4,300-digit limit for str()
        return "an integer of more than 4300 digits"
    if len(text) <= limit:
        return text
    size = f" ({len(value)} characters)" if isinstance(value, str) else ""
    return f"{text[:limit]}...{size}"


def printable(text: object) -> str:
    """``text`` (a cell of a user's file, an error message quoting one) with every character
    Python calls unprintable written as an escape (``\\x1b``, ``\\u202e``): the controls a
    terminal acts on (ESC and CSI start escape sequences; a newline would break the one line),
    the bidi overrides that reorder what is shown, line separators and unassigned code points.
    Printing it cannot move the cursor, clear the screen or disguise the text."""
    text = str(text)
    if text.isprintable():  # the usual case, at C speed
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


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


class FileWriteError(XarError):
    """A file xar writes cannot be written: a full disk, a read-only or immutable folder."""


class LinkError(XarError):
    """A folder xar writes into holds a link, a FIFO or a file where xar writes its own."""


class StudyError(XarError):
    """A user study cannot be prepared, opened or served as asked (``xar study``)."""


def short_text(value, what: str, limit: int, allowed: str, error: type[XarError]) -> str:
    """``value`` if it is a text of at most ``limit`` characters (checked before any pattern
    reads it), else ``error``: "``what`` <value>: a <type>, not a text; allowed: ``allowed``",
    or "...: too long; allowed: at most ``limit`` characters"."""
    if not isinstance(value, str):
        kind = type(value).__name__
        raise error(f"{what} {shown(value)}: {'an' if kind[0] in 'aeiou' else 'a'} {kind}, not "
                    f"a text; allowed: {allowed}")
    if len(value) > limit:
        raise error(f"{what} {shown(value)}: too long; allowed: at most {limit} characters")
    return value
