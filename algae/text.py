"""Text that came from a language model or its code, made safe to print and to store.

A reason, a description or a name may carry escape sequences (a terminal then sets its title,
writes the clipboard, moves the cursor or shows a forged line), line breaks or bidirectional
overrides. Each is escaped once, where the text enters the project: in the reasons that the
checks and the sandbox make, and in the fields that parsing takes from an answer.
"""

from __future__ import annotations

import re


def printable(text: str) -> str:
    """Every character that is not printable (controls, escape, line breaks, format and bidi
    characters, unusual spaces) written as its Python escape, e.g. '\\x1b'; the rest kept."""
    return "".join(
        ch if ch.isprintable() else ch.encode("unicode_escape").decode("ascii") for ch in text
    )


#: The longest verdict (a rejection reason) stored or quoted back to a model.
MAX_VERDICT_CHARACTERS = 2000

# An object's repr with its heap address (<function sum at 0x7f...>), or a module's with its
# file (<module 'numpy' from '/...'>): only the kind of object is kept.
_OBJECT_REPR = re.compile(r"<([A-Za-z_][\w.]*)[^<>]*?(?: at 0x[0-9A-Fa-f]+| from '[^']*')>")
_ADDRESS = re.compile(r"0x[0-9A-Fa-f]+")
# A file path: a slash that does not follow a word character (so 'a/b' and 'x / y' are kept),
# then at least one name.
_PATH = re.compile(r"(?<![\w.)\]])/[\w.+@~-]+(?:/[\w.+@~-]*)*")


def redacted(text: str) -> str:
    """The text without what describes this machine rather than the code: objects' reprs
    (their heap addresses, modules' files), any other hexadecimal address, and file paths.
    A verdict quotes exception messages that a code made, and a code can make them quote
    a module or a function (a KeyError on one)."""
    text = _OBJECT_REPR.sub(lambda m: f"<{m.group(1)}>", text)
    return _PATH.sub("<path>", _ADDRESS.sub("<address>", text))


def capped(text: str, limit: int) -> str:
    """At most `limit` characters, saying how many were left out."""
    if len(text) <= limit:
        return text
    note = f"... ({len(text) - limit} more characters)"
    return text[: max(0, limit - len(note))] + note


def verdict(text: str, limit: int = MAX_VERDICT_CHARACTERS) -> str:
    """A reason as it may be stored and quoted: printable, redacted, at most `limit` long.
    Redacted before it is made printable, so an escaped character cannot hide an address."""
    return capped(printable(redacted(text)), limit)
