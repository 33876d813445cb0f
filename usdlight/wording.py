"""Counting words in messages: "1 face", "2 faces", "1 of 4 faces has" (one helper for
every message that counts things, so none says "1 faces")."""

from __future__ import annotations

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
