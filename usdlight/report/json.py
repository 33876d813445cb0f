"""JSON output: stable key order, two-space indent, finite numbers only.

`dumps` writes exactly what ``json.dumps(document, indent=2, allow_nan=False,
ensure_ascii=False)`` writes (a test compares them), without the standard library's
indented encoder: that one is pure Python and yields token by token, and a normalize or lint
document of 10,000 meshes spends seconds in it. Here each container is written in one loop
with the common leaves (strings, numbers) inline; strings still go through the standard
library's C string escaper.
"""

from __future__ import annotations

from json.encoder import encode_basestring
from typing import Any

_INDENT = "  "
"""Two spaces per level."""


def dumps(document: Any) -> str:
    """`document` as JSON text ending in a newline. NaN and infinity are refused
    (ValueError); values other than dicts, lists, tuples, strings, numbers, booleans and None
    are refused (TypeError), as `json.dumps` refuses them."""
    out: list[str] = []
    _value(document, out, "\n")
    out.append("\n")
    return "".join(out)


def _float(value: float) -> str:
    if value != value or value in (float("inf"), float("-inf")):
        raise ValueError(f"Out of range float values are not JSON compliant: {value!r}")
    return float.__repr__(value)


def _key(key: Any) -> str:
    """A dict key as JSON writes it (keys are strings; numbers, booleans and None are
    converted as `json.dumps` converts them)."""
    if isinstance(key, str):
        return encode_basestring(key)
    if isinstance(key, float):
        return '"' + _float(key) + '"'
    if key is True:
        return '"true"'
    if key is False:
        return '"false"'
    if key is None:
        return '"null"'
    if isinstance(key, int):
        return '"' + int.__repr__(key) + '"'
    raise TypeError(f"keys must be str, int, float, bool or None, not {key.__class__.__name__}")


def _item(item: Any, out: list[str], newline: str) -> None:
    """`_value` for a container's item: the exact leaf types most items have first."""
    kind = type(item)
    if kind is str:
        out.append(encode_basestring(item))
    elif kind is int:
        out.append(int.__repr__(item))
    elif kind is float:
        out.append(_float(item))
    elif item is None:
        out.append("null")
    else:
        _value(item, out, newline)


def _value(value: Any, out: list[str], newline: str) -> None:
    """Append `value`'s JSON to `out`; `newline` is a newline and the indent of its level."""
    if isinstance(value, str):
        out.append(encode_basestring(value))
    elif value is None:
        out.append("null")
    elif value is True:
        out.append("true")
    elif value is False:
        out.append("false")
    elif isinstance(value, int):
        out.append(int.__repr__(value))
    elif isinstance(value, float):
        out.append(_float(value))
    elif isinstance(value, (list, tuple)):
        if not value:
            out.append("[]")
            return
        inner = newline + _INDENT
        separator = "[" + inner
        for item in value:
            out.append(separator)
            separator = "," + inner
            _item(item, out, inner)
        out.append(newline + "]")
    elif isinstance(value, dict):
        if not value:
            out.append("{}")
            return
        inner = newline + _INDENT
        separator = "{" + inner
        for key, item in value.items():
            out.append(separator)
            separator = "," + inner
            out.append(encode_basestring(key) if isinstance(key, str) else _key(key))
            out.append(": ")
            _item(item, out, inner)
        out.append(newline + "}")
    else:
        raise TypeError(f"Object of type {value.__class__.__name__} is not JSON serializable")
