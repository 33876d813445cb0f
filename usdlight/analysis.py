"""One stage's analysis: its scene and everything derived from it, each computed once.

An `Analysis` is built from a `Scene` (what extraction read from one stage at one time
code) and handed to whoever needs derived facts: the lint engine (normalized lights and
materials, mesh checks), `normalize`, the renderer's scene preparation. Each derived value
is computed the first time it is asked for and kept on the analysis itself, so one lint
normalizes a stage's materials once, however many rules read them; nothing is kept
anywhere else.

The stage-lifetime rule, stated here once: **a stage's scene (and what was derived from
it) is released before the stage closes.** The mesh arrays extraction reads from a `.usdc`
file view the file USD has mapped into memory, and when USD closes a file it copies every
array still viewing it (for a mesh of millions of triangles that copy costs more than the
lint). `stage_analysis` is how a stage is read, and it keeps the rule: it holds the
opened stage while the block runs and releases the analysis when the block ends, before
its own hold on the stage goes. After the block the analysis is empty (`scene` raises);
keep the results, not the analysis. This module imports no pxr: extraction is imported
when a stage is read.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from functools import cached_property
from typing import Any

from usdlight.scene.lights import LightNormalization
from usdlight.scene.materials import SceneMaterials
from usdlight.scene.mesh_checks import MeshChecks
from usdlight.scene.model import Scene

_DERIVED = ("lights", "materials", "mesh_checks", "rendering_space")
"""The cached properties of an `Analysis`: what `release` drops with the scene."""


class Analysis:
    """`scene` plus its derived values (computed on first use, then kept).

    A context manager too: `with Analysis(scene) as analysis:` releases it at the end of
    the block (see the module docs); `stage_analysis` is the way to read one from a stage.
    """

    def __init__(self, scene: Scene) -> None:
        self._scene: Scene | None = scene

    @classmethod
    def of(cls, source: Analysis | Scene) -> Analysis:
        """`source` if it is an analysis, else a new analysis of the scene `source`."""
        return source if isinstance(source, Analysis) else cls(source)

    @property
    def scene(self) -> Scene:
        """The scene; raises RuntimeError once the analysis was released."""
        if self._scene is None:
            raise RuntimeError("this analysis was released (its stage may have closed)")
        return self._scene

    @cached_property
    def lights(self) -> tuple[LightNormalization, ...]:
        """Every light prim normalized (docs/model.md §3), sorted by path."""
        from usdlight.scene.normalize import normalized_lights

        return normalized_lights(self.scene)

    @cached_property
    def materials(self) -> SceneMaterials:
        """Every material normalized (docs/model.md §4) and every mesh's material resolved."""
        from usdlight.scene.normalize import normalized_materials

        return normalized_materials(self.scene, target_space=self.rendering_space)

    @cached_property
    def mesh_checks(self) -> tuple[MeshChecks, ...]:
        """Every mesh's GEO facts, sorted by path."""
        from usdlight.scene.normalize import checked_meshes

        return checked_meshes(self.scene)

    @cached_property
    def rendering_space(self) -> str:
        """The stage's rendering colour space (its default prim's colorSpace), else Rec.709."""
        from usdlight.scene.normalize import rendering_space

        return rendering_space(self.scene)

    def release(self) -> None:
        """Drop the scene and every derived value (idempotent)."""
        self._scene = None
        for name in _DERIVED:
            self.__dict__.pop(name, None)

    def __enter__(self) -> Analysis:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


@contextlib.contextmanager
def stage_analysis(opened: Any, time: float | None) -> Iterator[Analysis]:
    """Read `opened` (a `usdlight.stage.OpenedStage`) at `time` into an Analysis, yield it,
    and release it when the block ends, while the stage is still held (the module docs'
    rule). `time` None is USD's EarliestTime (the default value, else the first sample).

    A value USD cannot read from a corrupt file raises `usdlight.stage.StageOpenError`
    (`stage.values_read`) when the block is entered; so does any other failure of the
    extraction, as itself. The block's own exceptions pass through unchanged.
    """
    from usdlight.scene.extract import scene_from_stage
    from usdlight.stage import values_read

    with values_read(opened.path):
        scene = scene_from_stage(opened, time)
    with Analysis(scene) as analysis:
        del scene  # the analysis holds the only reference
        yield analysis
    # only now, after the release, does this frame let go of `opened`
