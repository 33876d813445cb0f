"""`usdlight.report.json.dumps` writes exactly what the standard library's indented
encoder writes (the reference), and refuses what it refuses."""

from __future__ import annotations

import enum
import json
from typing import Any

import numpy as np
import pytest

from usdlight.report.json import dumps


def _reference(document: Any) -> str:
    return json.dumps(document, indent=2, allow_nan=False, ensure_ascii=False) + "\n"


class _Level(enum.IntEnum):
    HIGH = 3


def _random_document(rng: np.random.Generator, depth: int = 0) -> Any:
    leaves: list[Any] = [
        None, True, False, 0, -7, 2**70, 0.1, -0.0, 1e-300, 1e300, 3.0, "", "a\"b\\c\n\t",
        "é ✓ \u2028 \x00", "/World/Mesh_1", np.float64(0.25), _Level.HIGH,
    ]  # fmt: skip
    if depth > 3 or rng.random() < 0.4:
        return leaves[int(rng.integers(0, len(leaves)))]
    n = int(rng.integers(0, 5))
    if rng.random() < 0.5:
        keys: list[Any] = ["k", "é", "", "a b", 1, 2.5, True, False, None]
        return {keys[int(rng.integers(0, len(keys)))]: _random_document(rng, depth + 1)
                for _ in range(n)}  # fmt: skip
    items = [_random_document(rng, depth + 1) for _ in range(n)]
    return tuple(items) if rng.random() < 0.3 else items


@pytest.mark.parametrize("seed", range(20))
def test_dumps_is_the_standard_indented_encoding(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(25):
        document = _random_document(rng)
        assert dumps(document) == _reference(document)


def test_dumps_of_a_normalize_like_document() -> None:
    mesh = {"path": "/World/M", "points": 121, "faces": 200, "material": None,
            "normals": {"source": "primvar", "interpolation": "vertex", "kind": "averaged"},
            "subsets": [], "binding": {}, "ambient": [0.0, 0.5, 1.0]}  # fmt: skip
    document = {"schema": "usdlight.scene/1", "meshes": [mesh] * 50, "undrawn": []}
    assert dumps(document) == _reference(document)
    assert dumps(document).startswith('{\n  "schema": "usdlight.scene/1",\n  "meshes": [\n    {\n')


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf"), {"a": [float("nan")]}])
def test_dumps_refuses_non_finite_numbers(bad: Any) -> None:
    with pytest.raises(ValueError, match="Out of range float"):
        dumps(bad)
    with pytest.raises(ValueError, match="Out of range float"):
        _reference(bad)


@pytest.mark.parametrize("bad", [{"a": {1, 2}}, [object()], {(1, 2): 3}, np.int64(3)])
def test_dumps_refuses_what_json_refuses(bad: Any) -> None:
    with pytest.raises(TypeError):
        _reference(bad)
    with pytest.raises(TypeError):
        dumps(bad)
