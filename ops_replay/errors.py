"""User-facing errors: each carries a one-line message and maps to a CLI exit code.

A ``UserError`` is bad input or an unusable environment (unreadable scenario, unwritable output
directory); the CLI prints ``ops-replay: <message>`` on one line and exits with ``exit_code``.
Anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

MAX_MESSAGE_CHARS = 500
"""The longest one-line message shown; the rest is cut, with a count of what was cut."""


def one_line(message: object, limit: int = MAX_MESSAGE_CHARS) -> str:
    """``message`` as one printable line of at most ``limit`` characters (plus the note of
    what was cut): whitespace runs become one space, any other control character (and any
    non-printable one) is escaped as ``repr`` would (``\\x00``, ``\\x1b``, ``\\u2028``),
    so input bytes never reach the terminal raw."""
    text = " ".join(str(message).split())
    text = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
    if len(text) > limit:
        cut = len(text) - limit
        text = f"{text[:limit]}… ({cut} more characters cut)"
    return text


class UserError(Exception):
    """An error the user can fix; ``str(err)`` is a single printable line of at most
    :data:`MAX_MESSAGE_CHARS` characters (see :func:`one_line`)."""

    exit_code = 2

    def __init__(self, message: str) -> None:
        super().__init__(one_line(message))


class ScenarioError(UserError):
    """The scenario file is unreadable or invalid.

    The message names the file, the field and what was expected.
    """


class OutputError(UserError):
    """The output location cannot be written."""


class CaptureError(UserError):
    """The capture file cannot be read at all: missing, empty, not MCAP, or not an ops-replay
    capture. (A damaged but readable capture is not an error: it reads with ``damage`` set.)"""

    exit_code = 2


class ViewerError(UserError):
    """A viewer could not be started or reached (no display, port taken); the recording file
    is already complete when this is raised."""
