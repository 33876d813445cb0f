"""The Python API for publish hooks and tools: lint and normalize a stage in one call.

    import usdlight
    result = usdlight.lint_stage("asset.usda")          # or an open pxr.Usd.Stage
    if result.fails(usdlight.Severity.ERROR): ...
    scene = usdlight.normalize("asset.usda")            # lights, ambient, materials, meshes

Paths pick up `[tool.usdlight]` from the nearest `pyproject.toml` above the stage unless a
`config` is given. Everything returned is a frozen, typed object with `to_dict()`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from usdlight.config import Config, load_config
from usdlight.findings import Severity, StageResult
from usdlight.scene.lights import NormalizedLight
from usdlight.scene.materials import MeshShading, NormalizedMaterial
from usdlight.timesamples import TimeSpec

StageLike = Any
"""A path (str or os.PathLike) or an open `pxr.Usd.Stage`."""


def _opened(stage: StageLike) -> Any:
    from usdlight.stage import open_stage, wrap_stage

    if isinstance(stage, str | os.PathLike):
        return open_stage(stage)
    return wrap_stage(stage)


def _config_for(stage: StageLike, config: Config | None) -> Config:
    if config is not None:
        return config
    if isinstance(stage, str | os.PathLike):
        return load_config(start=Path(stage).resolve().parent)
    return load_config()


def lint_stage(
    stage: StageLike, config: Config | None = None, time: TimeSpec = None
) -> StageResult:
    """Lint one stage (a path or an open `pxr.Usd.Stage`); never raises for a bad stage.

    `time`: a time code, `"all"` (every authored sample, each defect once with the times it
    occurs at), or None for the config's `time` (default: USD's EarliestTime). A file that
    cannot be opened is an STG001 finding; a missing path raises FileNotFoundError.
    `result.fails(Severity.ERROR)` says whether to block a publish."""
    from usdlight.engine import lint_failure, lint_file, lint_opened
    from usdlight.scene.model import StageFailure
    from usdlight.stage import StageOpenError

    cfg = _config_for(stage, config)
    if isinstance(stage, str | os.PathLike):
        return lint_file(os.fspath(stage), cfg, time)
    try:
        opened = _opened(stage)
    except StageOpenError as exc:  # pragma: no cover - wrap_stage does not raise it
        return lint_failure(StageFailure(path=exc.path, reason=exc.reason), cfg)
    return lint_opened(opened, cfg, time)


@dataclass(frozen=True, slots=True)
class NormalizedScene:
    """A stage in the lecture's model: what `usdlight normalize` prints."""

    stage: str
    time: float | None
    ambient: tuple[float, float, float]
    lights: tuple[NormalizedLight, ...]
    materials: tuple[NormalizedMaterial, ...]
    meshes: tuple[MeshShading, ...]
    document: dict[str, Any]
    """The `usdlight.scene/1` JSON document (schemas/scene.schema.json)."""

    def to_dict(self) -> dict[str, Any]:
        return self.document


def normalize(stage: StageLike, time: float | None = None) -> NormalizedScene:
    """Lights, ambient term, materials and meshes of a stage in the lecture's model.

    A file that cannot be opened, or a value USD cannot read from it, raises
    `usdlight.stage.StageOpenError`; a missing path raises FileNotFoundError."""
    from usdlight.analysis import stage_analysis
    from usdlight.scene.lights import scene_ambient
    from usdlight.scene.model import READ_SCENE
    from usdlight.scene.serialize import scene_to_dict

    opened = _opened(stage)
    with stage_analysis(opened, time, READ_SCENE) as analysis:
        lights = analysis.lights
        shading = analysis.materials
        return NormalizedScene(
            stage=analysis.scene.stage.path,
            time=time,
            ambient=scene_ambient(lights),
            lights=tuple(
                sorted((x for n in lights for x in n.lights), key=lambda x: (x.path, x.part))
            ),
            materials=tuple(shading.listed()),
            meshes=shading.meshes,
            document=scene_to_dict(analysis),
        )


__all__ = ["NormalizedScene", "Severity", "lint_stage", "normalize"]
