"""One stage's analysis: its scene and everything derived from it, each computed once.

An `Analysis` is built from a `Scene` (what extraction read from one stage at one time
code) and handed to whoever needs derived facts: the lint engine (normalized lights and
materials, mesh checks), `normalize`, the renderer's scene preparation. Each derived value
is computed the first time it is asked for and kept on the analysis itself, so one lint
normalizes a stage's materials once, however many rules read them; nothing is kept
anywhere else, and an analysis lives exactly as long as its holder keeps it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from usdlight.scene.lights import LightNormalization
from usdlight.scene.materials import SceneMaterials
from usdlight.scene.mesh_checks import MeshChecks
from usdlight.scene.model import Scene


@dataclass(eq=False)
class Analysis:
    """`scene` plus its derived values (computed on first use, then kept)."""

    scene: Scene

    @cached_property
    def lights(self) -> tuple[LightNormalization, ...]:
        """Every light prim normalized (docs/model.md §3), sorted by path."""
        from usdlight.scene.normalize import normalized_lights

        return normalized_lights(self.scene)

    @cached_property
    def materials(self) -> SceneMaterials:
        """Every material normalized (docs/model.md §4) and every mesh's material resolved."""
        from usdlight.scene.normalize import normalized_materials

        return normalized_materials(self.scene)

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
