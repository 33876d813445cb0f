"""Shared fixtures: in-memory stages, JSON Schema validation, the shared corpus."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from usdlight import schemas
from usdlight.config import Config
from usdlight.engine import lint_scene
from usdlight.findings import StageResult
from usdlight.scene.extract import scene_from_stage
from usdlight.scene.model import Scene
from usdlight.stage import stage_from_text

REPO = Path(__file__).resolve().parent.parent
SCHEMAS = REPO / "schemas"
SAMPLES = REPO / "sample_stages"
CORPUS = Path(os.environ.get("USDLIGHT_CORPUS", REPO.parent / "shared" / "corpus"))
FIXABLE_SAMPLES = {
    "geo/bad_normals_scaled.usda": "GEO301",
    "geo/bad_normals_degenerate.usda": "GEO302",
    "geo/bad_normals_count.usda": "GEO303",
    "geo/bad_one_face_flipped.usda": "GEO304",
    "geo/bad_normals_wrong_type.usda": "GEO311",
}
"""Bundled samples `usdlight fix` repairs, with the code each one answers."""


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--update-golden",
        action="store_true",
        default=False,
        help="rewrite sample_stages/**/*.report.json from the current code (review the diff)",
    )
    parser.addoption(
        "--fuzz-count",
        type=int,
        default=None,
        help="run this many fuzz cases (tests/fuzz; default 300, fixed seeds)",
    )


def validate(document: Any, schema: str) -> None:
    """Validate `document` against schemas/<schema>.schema.json (raises on the first error),
    offline, through the installed schemas (`usdlight.schemas.validator`)."""
    schemas.validator(schema).validate(document)


@pytest.fixture
def make_scene() -> Callable[..., Scene]:
    """Build a Scene from .usda text (the `#usda 1.0` header is added when missing)."""

    def build(text: str, time: float | None = None) -> Scene:
        return scene_from_stage(stage_from_text(text), time)

    return build


@pytest.fixture
def lint_text() -> Callable[..., StageResult]:
    """Lint .usda text held in memory and return the stage's result."""

    def run(text: str, config: Config | None = None) -> StageResult:
        return lint_scene(scene_from_stage(stage_from_text(text)), config)

    return run


def corpus_or_skip() -> Path:
    if not CORPUS.is_dir():
        pytest.skip(f"the shared corpus is not at {CORPUS} (it is in CI; set USDLIGHT_CORPUS)")
    return CORPUS


def corpus_entry_stages() -> list[str]:
    """The entry stages MANIFEST.md lists (relative to the corpus), or [] without a corpus."""
    manifest = CORPUS / "MANIFEST.md"
    if not manifest.is_file():
        return []
    out = []
    for line in manifest.read_text(encoding="utf-8").splitlines():
        if line.startswith("### `") and line.endswith("`"):
            out.append(line[5:-1])
    return out
