"""Text that came from a language model or its code, made safe to print and to store.

A reason, a description or a name may carry escape sequences (a terminal then sets its title,
writes the clipboard, moves the cursor or shows a forged line), line breaks or bidirectional
overrides. Each is escaped once, where the text enters the project: in the reasons that the
checks and the sandbox make, and in the fields that parsing takes from an answer.
"""

from __future__ import annotations


def printable(text: str) -> str:
    """Every character that is not printable (controls, escape, line breaks, format and bidi
    characters, unusual spaces) written as its Python escape, e.g. '\\x1b'; the rest kept."""
    return "".join(
        ch if ch.isprintable() else ch.encode("unicode_escape").decode("ascii") for ch in text
    )
