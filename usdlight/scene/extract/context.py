"""What every extractor needs while it reads one stage at one time code (`Context`: the
time, what to read, the transform cache), the traversal they share, and the one-line
reason a failing USD call leaves in a record."""

from __future__ import annotations

import contextlib
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from pxr import Usd, UsdGeom, UsdLux

from usdlight.scene.extract.values import to_matrix
from usdlight.scene.model import READ_ALL, READ_EMITTER, Reads
from usdlight.stage import layer_label, time_code
from usdlight.wording import one_line

if TYPE_CHECKING:
    from usdlight.scene.extract.skinning import Skinning


class Context:
    """What every extractor needs: the time, what to read, a transform cache, the stage's
    folder."""

    def __init__(
        self,
        stage: Usd.Stage,
        time: float | None,
        stage_dir: Path | None,
        reads: Reads = READ_ALL,
        emitters: frozenset[str] = frozenset(),
    ) -> None:
        self.stage = stage
        self.time = time_code(time)
        self.xforms = UsdGeom.XformCache(self.time)
        self.stage_dir = stage_dir
        self.reads = reads
        self.emitters = emitters
        """Paths of the meshes GeometryLights emit from (read whole when lights are read)."""
        self.skinning: Skinning | None = None
        """Set by `scene_from_stage`: skinned meshes are posed."""

    def mesh_reads(self, prim: Usd.Prim) -> Reads:
        """What is read of the mesh `prim`: `reads`, and when lights are read and a light
        emits from it (MeshLightAPI on it, or a GeometryLight's target: `emitters`), its
        points and topology too (`READ_EMITTER`)."""
        reads = self.reads
        if not reads.lights or not reads.lacks(READ_EMITTER):
            return reads
        if str(prim.GetPath()) in self.emitters or prim.HasAPI(UsdLux.MeshLightAPI):
            return reads | READ_EMITTER
        return reads

    def layer_of(self, prim: Usd.Prim) -> str | None:
        with contextlib.suppress(Exception):
            stack = prim.GetPrimStack()
            if stack:
                return layer_label(stack[0].layer, self.stage_dir)
        return None

    def world(self, prim: Usd.Prim) -> np.ndarray[Any, Any]:
        return to_matrix(self.xforms.GetLocalToWorldTransform(prim))

    def visible(self, prim: Usd.Prim) -> bool:
        img = UsdGeom.Imageable(prim)
        if not img:
            return True
        return bool(img.ComputeVisibility(self.time) != UsdGeom.Tokens.invisible)


PREDICATE = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
"""The prims extraction visits: USD's default predicate (active, loaded, defined, not
abstract), through instance proxies."""


def stage_prims(stage: Usd.Stage) -> Iterable[Usd.Prim]:
    """Every prim of `stage` extraction visits (`PREDICATE`), in traversal order."""
    prims: Iterable[Usd.Prim] = stage.Traverse(PREDICATE)
    return prims


def failure_reason(exc: BaseException) -> str:
    """What a USD call that raised (a Tf.ErrorException from malformed data) said, on one
    line of at most 160 characters, for a record that says why it is unposed or undrawn."""
    return one_line(str(exc))[:160] or type(exc).__name__
