"""The one error a scenario raises: a value that cannot be simulated, named."""

import reprlib

# How much of a value an error shows: enough to recognise it, never a
# screenful (a YAML alias bomb of a few hundred bytes expands to megabytes).
_SHOWN = reprlib.Repr()
_SHOWN.maxlevel, _SHOWN.maxlist, _SHOWN.maxdict, _SHOWN.maxstring, _SHOWN.maxother = \
    2, 6, 6, 60, 60
# The longest message a command prints for one error, characters.
MAX_MESSAGE_CHARS = 2000


class ScenarioError(ValueError):
    """A scenario value that cannot be simulated; the message names it."""


def require(condition: bool, message: str) -> None:
    """Raises ScenarioError(``message``) unless ``condition`` holds."""
    if not condition:
        raise ScenarioError(message)


def shown(value) -> str:
    """``value`` as an error message shows it: its repr, cut short past a few
    items, levels or characters (with ``...``)."""
    return _SHOWN.repr(value)


def one_line_message(error: BaseException) -> str:
    """An error's message as a command prints it: at most MAX_MESSAGE_CHARS."""
    text = str(error)
    if len(text) <= MAX_MESSAGE_CHARS:
        return text
    return f"{text[:MAX_MESSAGE_CHARS]}... ({len(text) - MAX_MESSAGE_CHARS} characters more)"


def first_line(what, limit: int = 300) -> str:
    """The first line of an error's message (or of a text), at most
    ``limit`` characters; an error with no message, its type's name."""
    text = str(what).strip()
    if text:
        return text.splitlines()[0][:limit]
    return type(what).__name__ if isinstance(what, BaseException) else ""
