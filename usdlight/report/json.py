"""JSON output: stable key order, two-space indent, finite numbers only."""

from __future__ import annotations

import json
from typing import Any


def dumps(document: Any) -> str:
    """`document` as JSON text ending in a newline. NaN and infinity are refused."""
    return json.dumps(document, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
