"""The words of messages: counts ("1 face", "2 faces", "1 of 4 faces has": one helper for
every message that counts things, so none says "1 faces") and one-line texts (an
exception, a library's multi-line error) for findings and error lines."""

from __future__ import annotations

import sys

_IRREGULAR = {
    "face-vertex": "face-vertices",
    "vertex": "vertices",
    "mesh": "meshes",
    "index": "indices",
    "info": "info",
}
"""Plurals that are not the word plus "s"."""


def plural(word: str) -> str:
    """The plural of `word` (the last word of a phrase's head: "face" -> "faces")."""
    return _IRREGULAR.get(word, word + "s")


def count(n: int, singular: str, plural_form: str | None = None) -> str:
    """`1 face`, `0 faces`, `2 faces` (`plural_form` for phrases: "face with ...")."""
    return f"{n} {singular if n == 1 else (plural_form or plural(singular))}"


def agree(n: int, singular: str, plural_form: str) -> str:
    """The form of a verb phrase that goes with `n` things: `agree(1, "has", "have")`."""
    return singular if n == 1 else plural_form


def count_of(n: int, total: int, singular: str) -> str:
    """`1 of 4 faces`, `1 of 1 face`: the noun goes with the total."""
    return f"{n} of {count(total, singular)}"


def one_line(text: str) -> str:
    """`text` with every run of white space (newlines too) made one space, and trimmed."""
    return " ".join(text.split())


def exception_line(exc: BaseException) -> str:
    """`ExceptionType: message` on one line, or the type's name alone for an empty message.

    Never raises. `str()` of a pxr error raises when its message quotes invalid UTF-8 (the
    text parser quotes the bad line), so once pxr is loaded (only then can an exception
    carry its objects) the message is read through `usdlight.stage.error_text`, which
    reads a `Tf.ErrorException` as its errors' commentary. pxr is never imported here.
    """
    try:
        if "pxr" in sys.modules:
            from usdlight.stage import error_text

            message = error_text(exc)
        else:
            message = str(exc)
    except Exception:  # a __str__ that raises: the type's name is all there is to say
        message = ""
    text = one_line(message)
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__
